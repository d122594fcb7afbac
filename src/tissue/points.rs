//! Node sets to build tissues from: perturbed grids, hexagonal patches,
//! points read from a CSV file.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::path::Path;

/// An `n × n` grid of unit squares — `(n+1)²` nodes at integer
/// coordinates — each node moved by a uniform random offset in
/// `[−amplitude, amplitude]²` (seeded). A 10×10 grid has 121 nodes and 81
/// interior nodes (cells), the convention of the source study. An amplitude
/// ≤ 0 leaves the grid regular; a NaN one, or one so large that the offsets
/// overflow, gives NaN coordinates (refused by name by the triangulation).
pub fn perturbed_grid(n: usize, amplitude: f64, seed: u64) -> Vec<[f64; 2]> {
    rectangle_grid(n, n, amplitude, seed)
}

/// A grid of `nx × ny` unit squares, perturbed as [`perturbed_grid`].
pub fn rectangle_grid(nx: usize, ny: usize, amplitude: f64, seed: u64) -> Vec<[f64; 2]> {
    perturbed(square_rows(nx, ny), amplitude, seed)
}

/// The rows of an `nx × ny` grid of unit squares.
fn square_rows(nx: usize, ny: usize) -> impl Iterator<Item = [f64; 2]> {
    (0..=ny).flat_map(move |j| (0..=nx).map(move |i| [i as f64, j as f64]))
}

/// A hexagonal (triangular) lattice of unit spacing filling the rectangle
/// `[0, nx] × [0, ≈ny]`: rows `√3/2` apart (`round(ny / (√3/2))` of them
/// above the first), every other row shifted by ½ and closed by a node at
/// each end so that both sides stay straight; perturbed as
/// [`perturbed_grid`]. Its Delaunay cells are near-regular hexagons, the
/// Voronoi-like tissue of a relaxed epithelium.
pub fn hexagonal_grid(nx: usize, ny: usize, amplitude: f64, seed: u64) -> Vec<[f64; 2]> {
    let h = 3f64.sqrt() / 2.0;
    let rows = ((ny as f64 / h).round() as usize).max(1);
    let row = move |j: usize| {
        let y = j as f64 * h;
        let xs: Vec<f64> = if j.is_multiple_of(2) {
            (0..=nx).map(|i| i as f64).collect()
        } else {
            std::iter::once(0.0)
                .chain((0..nx).map(|i| i as f64 + 0.5))
                .chain(std::iter::once(nx as f64))
                .collect()
        };
        xs.into_iter().map(move |x| [x, y])
    };
    perturbed((0..=rows).flat_map(row), amplitude, seed)
}

/// The nodes of a hexagonal grid (as [`hexagonal_grid`] builds it).
pub fn hexagonal_grid_nodes(nx: usize, ny: usize) -> usize {
    let rows = ((ny as f64 / (3f64.sqrt() / 2.0)).round() as usize).max(1);
    let (even, odd) = (rows / 2 + 1, rows.div_ceil(2));
    even.saturating_mul(nx.saturating_add(1))
        .saturating_add(odd.saturating_mul(nx.saturating_add(2)))
}

/// `nodes` each moved by a uniform random offset in
/// `[−amplitude, amplitude]²` (seeded).
fn perturbed(nodes: impl Iterator<Item = [f64; 2]>, amplitude: f64, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = StdRng::seed_from_u64(seed);
    // an amplitude that is NaN or whose range overflows (the sampler would
    // panic) gives NaN coordinates, which the triangulation refuses by name
    let unusable = amplitude.is_nan() || (amplitude > 0.0 && !(2.0 * amplitude).is_finite());
    // (no capacity reserved from the sizes: callers that take sizes from
    // input bound them first; see `scenes::stretch::MAX_GRID_NODES`)
    nodes
        .map(|[x, y]| {
            let (dx, dy) = if unusable {
                (f64::NAN, f64::NAN)
            } else if amplitude > 0.0 {
                (
                    rng.random_range(-amplitude..amplitude),
                    rng.random_range(-amplitude..amplitude),
                )
            } else {
                (0.0, 0.0)
            };
            [x + dx, y + dy]
        })
        .collect()
}

/// Where a planar scene's cell centres come from.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Centres {
    /// The perturbed grid of unit squares ([`rectangle_grid`]).
    #[default]
    Square,
    /// The perturbed hexagonal lattice ([`hexagonal_grid`]).
    Hexagonal,
    /// The points of a CSV file ([`centres_from_csv`]); the grid, the
    /// amplitude and the seed do not apply.
    File {
        /// The file (as the scene names it, resolved).
        path: std::path::PathBuf,
        /// Its points.
        points: std::sync::Arc<Vec<[f64; 2]>>,
    },
}

impl Centres {
    /// The centres of a scene of `nx × ny` squares perturbed by
    /// `amplitude` (`seed`).
    pub fn points(&self, nx: usize, ny: usize, amplitude: f64, seed: u64) -> Vec<[f64; 2]> {
        match self {
            Centres::Square => rectangle_grid(nx, ny, amplitude, seed),
            Centres::Hexagonal => hexagonal_grid(nx, ny, amplitude, seed),
            Centres::File { points, .. } => points.to_vec(),
        }
    }

    /// How many there are (without building them).
    pub fn count(&self, nx: usize, ny: usize) -> usize {
        match self {
            Centres::Square => nx.saturating_add(1).saturating_mul(ny.saturating_add(1)),
            Centres::Hexagonal => hexagonal_grid_nodes(nx, ny),
            Centres::File { points, .. } => points.len(),
        }
    }

    /// The width `x_max − x_min` of the unperturbed layout (`nx` for the
    /// grids; the points' extent for a file).
    pub fn width(&self, nx: usize) -> f64 {
        match self {
            Centres::File { points, .. } => {
                let (lo, hi) = points
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                        (l.min(p[0]), h.max(p[0]))
                    });
                hi - lo
            }
            _ => nx as f64,
        }
    }
}

/// A hexagonal patch of unit spacing: the centre and `rings` rings of
/// neighbours (`1 + 3 rings (rings + 1)` nodes).
pub fn hexagonal_patch(rings: usize) -> Vec<[f64; 2]> {
    let r = rings as i64;
    let mut p = Vec::new();
    for q in -r..=r {
        for s in (-r).max(-q - r)..=r.min(-q + r) {
            let (q, s) = (q as f64, s as f64);
            p.push([q + 0.5 * s, s * 3f64.sqrt() / 2.0]);
        }
    }
    p
}

/// Why a points file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum PointsError {
    /// The file could not be read.
    #[error("cannot read points file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A line is not two numbers.
    #[error("{path}:{line}: expected two numbers 'x,y', found '{text}'")]
    Malformed {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The offending line.
        text: String,
    },
    /// A coordinate is NaN or infinite.
    #[error("{path}:{line}: coordinate is not finite")]
    NonFinite {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
    },
    /// A coordinate the triangulation's exact predicates cannot take.
    #[error(
        "{path}:{line}: coordinate {value:e} is out of the triangulation's range (|x| must be 0 or in [{:.1e}, {:.1e}]: rescale the points)",
        spade::MIN_ALLOWED_VALUE,
        spade::MAX_ALLOWED_VALUE
    )]
    OutOfRange {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The coordinate.
        value: f64,
    },
    /// Fewer points than a tissue needs.
    #[error("{path}: {count} points; a tissue needs at least 3")]
    TooFew {
        /// The file.
        path: String,
        /// The points read.
        count: usize,
    },
    /// Two points coincide.
    #[error("{path}:{line}: the point coincides with the one on line {first}")]
    Duplicate {
        /// The file.
        path: String,
        /// 1-based line of the second point.
        line: usize,
        /// 1-based line of the first.
        first: usize,
    },
    /// Every point is on one line: no triangle.
    #[error("{path}: all {count} points are on one line (no triangle)")]
    Collinear {
        /// The file.
        path: String,
        /// The points read.
        count: usize,
    },
}

/// Points from a CSV file: one `x,y` pair per line (comma, semicolon or
/// white space between them); a leading byte-order mark, blank lines, `#`
/// comments and a first line with a field that is not a number (a header)
/// are skipped.
pub fn points_from_csv(path: &Path) -> Result<Vec<[f64; 2]>, PointsError> {
    Ok(read_points(path)?.into_iter().map(|(p, _)| p).collect())
}

/// The cell centres of a tissue from a CSV file (as [`points_from_csv`]
/// reads it), checked: at least 3 points, no two equal, not all on one
/// line — each an error naming the file (and the lines).
pub fn centres_from_csv(path: &Path) -> Result<Vec<[f64; 2]>, PointsError> {
    let name = path.display().to_string();
    let points = read_points(path)?;
    if points.len() < 3 {
        return Err(PointsError::TooFew {
            path: name,
            count: points.len(),
        });
    }
    for &(p, line) in &points {
        if let Some(&value) = p.iter().find(|x| {
            let a = x.abs();
            a > spade::MAX_ALLOWED_VALUE || (a < spade::MIN_ALLOWED_VALUE && a != 0.0)
        }) {
            return Err(PointsError::OutOfRange {
                path: name,
                line,
                value,
            });
        }
    }
    let mut sorted: Vec<&([f64; 2], usize)> = points.iter().collect();
    sorted.sort_by(|a, b| {
        (a.0[0], a.0[1], a.1)
            .partial_cmp(&(b.0[0], b.0[1], b.1))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    if let Some(w) = sorted.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(PointsError::Duplicate {
            path: name,
            line: w[1].1,
            first: w[0].1,
        });
    }
    // collinear: every point within round-off of the line through the
    // first point and the one farthest from it
    let p0 = points[0].0;
    let d = |p: [f64; 2]| [p[0] - p0[0], p[1] - p0[1]];
    let far = points
        .iter()
        .map(|(p, _)| d(*p))
        .max_by(|a, b| (a[0].hypot(a[1])).total_cmp(&b[0].hypot(b[1])))
        .unwrap_or([0.0; 2]);
    // (relative to the farthest distance: no square of a coordinate that
    // could overflow)
    let scale = far[0].hypot(far[1]);
    let unit = far.map(|x| x / scale);
    let off_line = points.iter().any(|(p, _)| {
        let q = d(*p);
        (unit[0] * q[1] - unit[1] * q[0]).abs() > 1e-12 * scale
    });
    if !off_line {
        return Err(PointsError::Collinear {
            path: name,
            count: points.len(),
        });
    }
    Ok(points.into_iter().map(|(p, _)| p).collect())
}

/// The points of a CSV file with their 1-based lines.
fn read_points(path: &Path) -> Result<Vec<([f64; 2], usize)>, PointsError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| PointsError::Io {
        path: name.clone(),
        source,
    })?;
    // a byte-order mark (as some spreadsheets write) is not part of the
    // first line: left there, it made a numeric first row read as a header
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut points = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line
            .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
            .filter(|f| !f.is_empty())
            .collect();
        let parsed: Option<Vec<f64>> = fields.iter().map(|f| f.parse().ok()).collect();
        match parsed.as_deref() {
            Some(&[x, y]) => {
                if !(x.is_finite() && y.is_finite()) {
                    return Err(PointsError::NonFinite {
                        path: name,
                        line: k + 1,
                    });
                }
                points.push(([x, y], k + 1));
            }
            // a header: a first line with a field that is not a number
            // (one of numbers alone, `0,0,0`, is data, and malformed)
            None if k == 0 => {}
            _ => {
                return Err(PointsError::Malformed {
                    path: name,
                    line: k + 1,
                    text: raw.to_string(),
                });
            }
        }
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::abs_diff_eq;

    #[test]
    fn generators_have_the_stated_counts() {
        assert_eq!(perturbed_grid(10, 0.1, 1).len(), 121);
        assert_eq!(hexagonal_patch(3).len(), 37);
        let g = perturbed_grid(4, 0.1, 7);
        assert!(g.iter().enumerate().all(|(k, p)| {
            let (i, j) = ((k % 5) as f64, (k / 5) as f64);
            abs_diff_eq!(p[0], i, epsilon = 0.1) && abs_diff_eq!(p[1], j, epsilon = 0.1)
        }));
        assert_eq!(perturbed_grid(4, 0.1, 7), g, "seeded");
    }

    #[test]
    fn csv_points_with_header_comments_and_errors() {
        let dir = std::env::temp_dir().join(format!("monolayer-points-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let ok = dir.join("ok.csv");
        std::fs::write(&ok, "x,y\n0,0\n1.5, 2 # a comment\n\n3;4\n5 6\n").unwrap();
        assert_eq!(
            points_from_csv(&ok).unwrap(),
            vec![[0.0, 0.0], [1.5, 2.0], [3.0, 4.0], [5.0, 6.0]]
        );
        let bad = dir.join("bad.csv");
        std::fs::write(&bad, "0,0\n1,two\n").unwrap();
        let e = points_from_csv(&bad).unwrap_err().to_string();
        assert!(e.contains(":2:") && e.contains("1,two"), "{e}");
        let nan = dir.join("nan.csv");
        std::fs::write(&nan, "0,0\nNaN,1\n").unwrap();
        assert!(
            points_from_csv(&nan)
                .unwrap_err()
                .to_string()
                .contains("not finite")
        );
        assert!(points_from_csv(&dir.join("missing.csv")).is_err());
    }

    /// A file that starts with a UTF-8 byte-order mark and has no header
    /// keeps its first row; a first line of numbers is data (three of them
    /// an error naming it), never a header dropped without a word.
    #[test]
    fn a_bom_or_a_numeric_first_line_keeps_every_row() {
        let dir = std::env::temp_dir().join(format!("monolayer-bom-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let grid: String = perturbed_grid(10, 0.0, 1)
            .iter()
            .map(|p| format!("{},{}\n", p[0], p[1]))
            .collect();
        let file = dir.join("bom.csv");
        for text in [format!("\u{feff}{grid}"), format!("\u{feff}x,y\n{grid}")] {
            std::fs::write(&file, &text).unwrap();
            assert_eq!(points_from_csv(&file).unwrap().len(), 121, "{text:.20}");
        }
        std::fs::write(&file, format!("0,0,0\n{grid}")).unwrap();
        let e = points_from_csv(&file).unwrap_err().to_string();
        assert!(e.contains(":1:") && e.contains("'0,0,0'"), "{e}");
    }
}
