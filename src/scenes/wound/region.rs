//! Which cells a wound ablates (issue 40, item 4: protocols without Rust).
//!
//! The source ablates "the N cells nearest the centre"; a user also wants
//! cells by id (as the frames' `cell_id` names them), the cells of a region
//! drawn as a polygon, and several wounds at once. A cell is its node
//! (`Cell::node`, the frames' `cell_id`), and every selection is made on
//! the *initial* node positions, when the tissue is built: the same cells
//! whatever the contraction before the ablation does, and the same ids in
//! every frame.

use crate::pipeline::SceneError;
use crate::tissue::Tissue;
use std::collections::BTreeSet;

/// A choice of ablated cells other than the disc of
/// [`WoundHealing::ablated_cells`](super::WoundHealing::ablated_cells)
/// cells nearest [`WoundHealing::centre`](super::WoundHealing::centre).
#[derive(Clone, Debug, PartialEq)]
pub enum WoundRegion {
    /// These cells, by id (a cell's id is its node index).
    Cells(Vec<u32>),
    /// The cells whose node lies inside this polygon (`[x, y]` corners in
    /// order, either orientation, closed implicitly; the even–odd rule, so
    /// a self-crossing outline keeps the parts it encloses an odd number of
    /// times; a node exactly on an edge may fall either side).
    Polygon(Vec<[f64; 2]>),
    /// Several wounds: each disc the `cells` cells whose nodes lie nearest
    /// its centre. The discs take different cells.
    Discs(Vec<Disc>),
}

/// One wound of [`WoundRegion::Discs`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    /// Its centre (ℓ).
    pub centre: [f64; 2],
    /// How many cells it ablates (≥ 1).
    pub cells: usize,
}

impl WoundRegion {
    /// The scene-file key of this selection (`wound.cells`, …).
    pub fn key(&self) -> &'static str {
        match self {
            WoundRegion::Cells(_) => "wound.cells",
            WoundRegion::Polygon(_) => "wound.polygon",
            WoundRegion::Discs(_) => "wound.discs",
        }
    }

    /// The selection as the TOML value of its key (floats read back bit
    /// for bit).
    pub fn literal(&self) -> String {
        match self {
            WoundRegion::Cells(ids) => {
                let ids: Vec<String> = ids.iter().map(u32::to_string).collect();
                format!("[{}]", ids.join(", "))
            }
            WoundRegion::Polygon(corners) => super::rows(corners.iter().map(|c| &c[..])),
            WoundRegion::Discs(discs) => {
                let row = |d: &Disc| format!("[{:?}, {:?}, {}]", d.centre[0], d.centre[1], d.cells);
                format!("[{}]", discs.iter().map(row).collect::<Vec<_>>().join(", "))
            }
        }
    }

    /// Refuses a selection no tissue can take, naming its key: no cell
    /// id, an id given twice, fewer than 3 corners, a corner or a centre
    /// not finite, a polygon of zero area, a disc of no cell.
    pub fn validate(&self) -> Result<(), SceneError> {
        let invalid = |why: String| {
            Err(SceneError::Invalid {
                key: self.key(),
                why,
            })
        };
        match self {
            WoundRegion::Cells(ids) => {
                if ids.is_empty() {
                    return invalid("no cell id: list the ids of the cells to ablate".into());
                }
                let mut seen = BTreeSet::new();
                if let Some(id) = ids.iter().find(|&&id| !seen.insert(id)) {
                    return invalid(format!("cell {id} is listed twice: list each cell once"));
                }
            }
            WoundRegion::Polygon(corners) => {
                if corners.len() < 3 {
                    return invalid(format!(
                        "{} corner{}: a polygon has at least 3 [x, y] corners",
                        corners.len(),
                        if corners.len() == 1 { "" } else { "s" }
                    ));
                }
                if let Some(k) = corners
                    .iter()
                    .position(|p| !p.iter().all(|x| x.is_finite()))
                {
                    let [x, y] = corners[k];
                    return invalid(format!("corner {k} is [{x}, {y}]: give finite coordinates"));
                }
                if polygon_area(corners) == 0.0 {
                    return invalid(
                        "the corners enclose no area (all on one line): give the outline of a region"
                            .into(),
                    );
                }
            }
            WoundRegion::Discs(discs) => {
                if discs.is_empty() {
                    return invalid("no disc: give [x, y, cells] for each wound".into());
                }
                for (k, d) in discs.iter().enumerate() {
                    if !d.centre.iter().all(|x| x.is_finite()) {
                        let [x, y] = d.centre;
                        return invalid(format!(
                            "disc {k} is centred at [{x}, {y}]: give a finite centre"
                        ));
                    }
                    if d.cells == 0 {
                        return invalid(format!(
                            "disc {k} ablates 0 cells: give each disc ≥ 1 cell"
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The cells of `tissue` this selection ablates, in the order chosen
    /// (ids as listed; a polygon's by id; each disc's nearest first, disc
    /// after disc). Errors name the key: an id that is not a cell, an
    /// empty selection, every cell selected, discs sharing a cell.
    pub fn cells(&self, tissue: &Tissue) -> Result<Vec<u32>, SceneError> {
        self.validate()?;
        let invalid = |why: String| {
            Err(SceneError::Invalid {
                key: self.key(),
                why,
            })
        };
        let all: Vec<u32> = tissue.topology.cells().iter().map(|c| c.node).collect();
        let selected = match self {
            WoundRegion::Cells(ids) => {
                let cells: BTreeSet<u32> = all.iter().copied().collect();
                if let Some(&id) = ids.iter().find(|id| !cells.contains(id)) {
                    let what = if (id as usize) < tissue.nodes.len() {
                        "a node on the boundary or outside every cell"
                    } else {
                        "not a node"
                    };
                    return invalid(format!(
                        "{id} is {what}, not a cell (the tissue's {} cells are its interior \
                         nodes, ids {}…{}): use the cell_id of a frame",
                        all.len(),
                        all.iter().min().unwrap_or(&0),
                        all.iter().max().unwrap_or(&0),
                    ));
                }
                ids.clone()
            }
            WoundRegion::Polygon(corners) => {
                let inside: Vec<u32> = all
                    .iter()
                    .copied()
                    .filter(|&c| inside(corners, tissue.nodes[c as usize]))
                    .collect();
                if inside.is_empty() {
                    return invalid(
                        "no cell's node lies inside the polygon: draw it around the cells to \
                         ablate (coordinates in ℓ, those of the frames' nodes)"
                            .into(),
                    );
                }
                inside
            }
            WoundRegion::Discs(discs) => {
                let mut taken: Vec<u32> = Vec::new();
                for (k, d) in discs.iter().enumerate() {
                    let disc = nearest(tissue, d.cells, Some(d.centre));
                    if let Some((j, &c)) = disc.iter().find_map(|c| {
                        taken
                            .iter()
                            .position(|t| t == c)
                            .map(|p| (owner(discs, p), c))
                    }) {
                        return invalid(format!(
                            "discs {j} and {k} both take cell {c}: move them apart, or merge \
                             them into one disc"
                        ));
                    }
                    taken.extend(disc);
                }
                taken
            }
        };
        if selected.len() >= all.len() {
            return invalid(format!(
                "{} cells selected, the tissue has {}: a wound keeps some cells intact",
                selected.len(),
                all.len()
            ));
        }
        Ok(selected)
    }
}

/// The disc that took the `p`-th cell of the discs' list (each disc
/// appends its cells in turn).
fn owner(discs: &[Disc], p: usize) -> usize {
    let mut end = 0;
    for (k, d) in discs.iter().enumerate() {
        end += d.cells;
        if p < end {
            return k;
        }
    }
    discs.len().saturating_sub(1)
}

/// The `k` cells whose nodes lie nearest `centre` (ties by id), by default
/// the centroid of the nodes: the source's central wound.
pub(super) fn nearest(t: &Tissue, k: usize, centre: Option<[f64; 2]>) -> Vec<u32> {
    let n = t.nodes.len() as f64;
    let c = centre.unwrap_or_else(|| {
        t.nodes
            .iter()
            .fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n])
    });
    let mut cells: Vec<u32> = t.topology.cells().iter().map(|c| c.node).collect();
    let d = |i: u32| {
        let p = t.nodes[i as usize];
        (p[0] - c[0]).hypot(p[1] - c[1])
    };
    cells.sort_by(|&a, &b| d(a).total_cmp(&d(b)));
    cells.truncate(k);
    cells
}

/// Whether `p` lies inside the polygon `corners` (even–odd rule: a ray to
/// `+x` crosses its edges an odd number of times).
fn inside(corners: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut odd = false;
    let mut j = corners.len() - 1;
    for (i, a) in corners.iter().enumerate() {
        let b = corners[j];
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                odd = !odd;
            }
        }
        j = i;
    }
    odd
}

/// The signed area of the polygon `corners` (shoelace formula).
fn polygon_area(corners: &[[f64; 2]]) -> f64 {
    let n = corners.len();
    (0..n)
        .map(|i| {
            let (a, b) = (corners[i], corners[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_even_odd_rule_keeps_the_inside() {
        let square = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert!(inside(&square, [1.0, 1.0]));
        assert!(inside(&square, [1.9, 0.1]));
        assert!(!inside(&square, [2.1, 1.0]));
        assert!(!inside(&square, [1.0, -0.1]));
        // clockwise the same
        let mut cw = square;
        cw.reverse();
        assert!(inside(&cw, [1.0, 1.0]) && !inside(&cw, [3.0, 1.0]));
        // an L: the notch is outside
        let l = [
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        assert!(inside(&l, [0.5, 1.5]) && !inside(&l, [1.5, 1.5]));
        assert_eq!(polygon_area(&square), 4.0);
        assert_eq!(polygon_area(&l), 3.0);
    }

    #[test]
    fn bad_selections_name_their_key() {
        let why = |r: WoundRegion| match r.validate() {
            Err(SceneError::Invalid { key, why }) => format!("{key}: {why}"),
            other => panic!("{other:?}"),
        };
        assert!(why(WoundRegion::Cells(vec![])).starts_with("wound.cells: no cell id"));
        assert!(why(WoundRegion::Cells(vec![3, 4, 3])).contains("cell 3 is listed twice"));
        let two = WoundRegion::Polygon(vec![[0.0, 0.0], [1.0, 1.0]]);
        assert!(why(two).starts_with("wound.polygon: 2 corners"));
        let flat = WoundRegion::Polygon(vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]);
        assert!(why(flat).contains("enclose no area"));
        let nan = WoundRegion::Polygon(vec![[0.0, 0.0], [1.0, f64::NAN], [2.0, 0.0]]);
        assert!(why(nan).contains("corner 1 is [1, NaN]"));
        let empty = Disc {
            centre: [1.0, 1.0],
            cells: 0,
        };
        assert!(why(WoundRegion::Discs(vec![empty])).contains("disc 0 ablates 0 cells"));
        assert!(why(WoundRegion::Discs(vec![])).starts_with("wound.discs: no disc"));
    }
}
