//! The wound's outline and the wound-edge vertices a remodelling creates
//! (the source's §6.1, "Mapping of new vertices", Fig. 6.1).
//!
//! The outline is the closed polygon of the wound ring (MODEL.md §8b): the
//! vertex bars between an ablated and an intact cell, each a segment
//! between two wound-edge vertices. After a topology change a wound-edge
//! vertex on a new triangle has no ξ of its own. Started at the barycentre
//! of its triangle (the source), it leaves the outline the wound had, and
//! the outline's length jumps at the flip: in S7 remodelled by up to 11.7×
//! (s7-full 5.5×) the change of that length over the steps around the
//! flip (tests/wound_edge.rs). Here it is placed on the previous outline
//! instead (there 0.68× and 0.068×): at the point of the outline nearest the barycentre
//! among those inside its triangle (the admissible ξ region: every
//! barycentric coordinate at least the margin of the ξ bound,
//! [`XI_MARGIN`], when that bound is on). Only when the outline misses the
//! triangle is the vertex clamped: the admissible point nearest to the
//! outline's point nearest the barycentre; [`WoundEdgeMapping`] counts
//! those and says how far off the outline they are.

use super::builder::Tissue;
use super::spec::XI_MARGIN;
use monolayer_elements::nalgebra::{Matrix2, Vector2};

/// A point of the plane.
type Point = Vector2<f64>;

/// The wound's outline at a state: the wound-ring vertex bars as segments
/// between the positions of their two wound-edge vertices (in the plane).
#[derive(Clone, Debug, PartialEq)]
pub struct WoundOutline {
    segments: Vec<[Point; 2]>,
}

/// How the new wound-edge vertices of a remodelling were placed
/// ([`Tissue::place_new_wound_edge_vertices`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WoundEdgeMapping {
    /// New wound-edge vertices placed on the previous outline.
    pub on_outline: usize,
    /// New wound-edge vertices whose admissible triangle the previous
    /// outline misses: clamped to the admissible point nearest to the
    /// outline's point nearest their barycentre.
    pub clamped: usize,
    /// The largest distance of a clamped vertex from the previous outline,
    /// relative to the mean nodal edge length (0 when none was clamped).
    pub max_clamp_distance: f64,
    /// New wound-edge vertices left at the barycentre: their triangle is
    /// degenerate (no barycentric coordinates of a point).
    pub at_barycentre: usize,
}

impl WoundEdgeMapping {
    /// The new wound-edge vertices seen.
    pub fn total(&self) -> usize {
        self.on_outline + self.clamped + self.at_barycentre
    }
}

impl WoundOutline {
    /// The outline's segments (the ring's vertex bars, in the order of the
    /// topology's interior edges).
    pub fn segments(&self) -> impl Iterator<Item = [[f64; 2]; 2]> + '_ {
        self.segments.iter().map(|s| s.map(|p| [p.x, p.y]))
    }

    /// Its length: the sum of the ring's vertex-bar lengths.
    pub fn length(&self) -> f64 {
        self.segments.iter().map(|[p, q]| (q - p).norm()).sum()
    }

    /// The distance of `p` from the outline (∞ for an empty outline).
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let p = Point::from(p);
        self.segments
            .iter()
            .map(|s| (nearest_on_segment(s, p, 0.0, 1.0) - p).norm())
            .fold(f64::INFINITY, f64::min)
    }

    /// The point of the outline nearest to `p` (None for an empty outline).
    fn nearest(&self, p: Point) -> Option<Point> {
        self.segments
            .iter()
            .map(|s| nearest_on_segment(s, p, 0.0, 1.0))
            .min_by(|a, b| (a - p).norm_squared().total_cmp(&(b - p).norm_squared()))
    }

    /// The point of the outline nearest to `target` among those whose
    /// barycentric coordinates in `triangle` are all at least `margin`,
    /// as those coordinates; None when the outline misses that region.
    fn nearest_within(&self, triangle: &Barycentric, margin: f64, target: Point) -> Option<Point> {
        let mut best: Option<(f64, Point)> = None;
        for s in &self.segments {
            let (l0, l1) = (triangle.coordinates(s[0]), triangle.coordinates(s[1]));
            // λ_k(t) = λ_k(s0) + t (λ_k(s1) − λ_k(s0)) ≥ margin on t ∈ [lo, hi]
            let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
            for k in 0..3 {
                let (a, slope) = (l0[k] - margin, l1[k] - l0[k]);
                if slope == 0.0 {
                    if a < 0.0 {
                        hi = -1.0;
                    }
                } else if slope > 0.0 {
                    lo = lo.max(-a / slope);
                } else {
                    hi = hi.min(-a / slope);
                }
            }
            if lo > hi {
                continue;
            }
            let p = nearest_on_segment(s, target, lo, hi);
            let d = (p - target).norm_squared();
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, p));
            }
        }
        best.map(|(_, p)| p)
    }
}

/// The point of the segment `s` at a parameter in `[lo, hi]` ⊆ `[0, 1]`
/// nearest to `p`.
fn nearest_on_segment(s: &[Point; 2], p: Point, lo: f64, hi: f64) -> Point {
    let d = s[1] - s[0];
    let len2 = d.norm_squared();
    let t = if len2 > 0.0 {
        (d.dot(&(p - s[0])) / len2).clamp(lo, hi)
    } else {
        lo
    };
    s[0] + t * d
}

/// Barycentric coordinates in a triangle `(a, b, c)`: `p = λ1 a + λ2 b +
/// λ3 c`, `λ1 + λ2 + λ3 = 1` (`(λ1, λ2)` is the vertex's ξ, MODEL.md §2).
struct Barycentric {
    corners: [Point; 3],
    inverse: Matrix2<f64>,
}

impl Barycentric {
    /// None for a degenerate triangle (area below 1e-12 of the square of
    /// its longest side).
    fn new(corners: [Point; 3]) -> Option<Self> {
        let [a, b, c] = corners;
        let m = Matrix2::from_columns(&[a - c, b - c]);
        let longest = [a - b, b - c, c - a]
            .iter()
            .map(|e| e.norm_squared())
            .fold(0.0, f64::max);
        let area = m.determinant().abs();
        if area.is_nan() || area <= 1e-12 * longest {
            return None;
        }
        Some(Self {
            corners,
            inverse: m.try_inverse()?,
        })
    }

    fn coordinates(&self, p: Point) -> [f64; 3] {
        let xi = self.inverse * (p - self.corners[2]);
        [xi.x, xi.y, 1.0 - xi.x - xi.y]
    }

    /// The point of the triangle's region `λ_k ≥ margin` nearest to `p`.
    fn clamp(&self, p: Point, margin: f64) -> Point {
        if self.coordinates(p).iter().all(|&l| l >= margin) {
            return p;
        }
        let g = (self.corners[0] + self.corners[1] + self.corners[2]) / 3.0;
        let inner = self.corners.map(|c| g + (1.0 - 3.0 * margin) * (c - g));
        (0..3)
            .map(|k| nearest_on_segment(&[inner[k], inner[(k + 1) % 3]], p, 0.0, 1.0))
            .min_by(|a, b| (a - p).norm_squared().total_cmp(&(b - p).norm_squared()))
            .unwrap_or(g)
    }
}

impl<const D: usize> Tissue<D> {
    /// Whether triangle `t`'s vertex is on the wound edge: its triangle has
    /// both an ablated and an intact node (MODEL.md §8b).
    pub fn is_wound_edge_vertex(&self, t: usize) -> bool {
        let cut = self.topology.triangles()[t]
            .iter()
            .filter(|&&n| self.is_ablated(n))
            .count();
        cut > 0 && cut < 3
    }

    /// The wound's outline at state `u`: the wound-ring vertex bars (interior
    /// edges with one ablated end) as segments. None on a surface in space,
    /// and without a ring (no wound).
    pub fn wound_outline(&self, u: &[f64]) -> Option<WoundOutline> {
        if D != 2 || self.spec.wound.ablated.is_empty() {
            return None;
        }
        let at = |t: u32| {
            let y = self.vertex_position(u, t as usize);
            Point::new(y[0], y[1])
        };
        let segments: Vec<[Point; 2]> = self
            .topology
            .interior_edges()
            .filter(|e| e.nodes.iter().filter(|&&n| self.is_ablated(n)).count() == 1)
            .map(|e| e.triangles.map(at))
            .collect();
        (!segments.is_empty()).then_some(WoundOutline { segments })
    }

    /// Places the relaxed wound-edge vertices of the triangles `new` (in
    /// state `u`, which holds their ξ) on `outline`, the outline the wound
    /// had before the topology changed; every other ξ is left as it is.
    /// The admissible region is every barycentric coordinate ≥
    /// [`XI_MARGIN`] with the ξ bound on ([`TissueSpec::xi_bound`]), ≥ 0
    /// without it.
    ///
    /// [`TissueSpec::xi_bound`]: super::TissueSpec::xi_bound
    pub fn place_new_wound_edge_vertices(
        &self,
        u: &mut [f64],
        new: impl IntoIterator<Item = usize>,
        outline: &WoundOutline,
    ) -> WoundEdgeMapping {
        let mut report = WoundEdgeMapping::default();
        if D != 2 {
            return report;
        }
        let margin = if self.spec.xi_bound { XI_MARGIN } else { 0.0 };
        let scale = self.mean_edge_length(u);
        for t in new {
            let Some(d) = self.xi_dof[t] else { continue };
            if !self.is_wound_edge_vertex(t) {
                continue;
            }
            let corners = self.topology.triangles()[t].map(|n| {
                let x = self.node_position(u, n as usize);
                Point::new(x[0], x[1])
            });
            let Some(triangle) = Barycentric::new(corners) else {
                report.at_barycentre += 1;
                continue;
            };
            let g = (corners[0] + corners[1] + corners[2]) / 3.0;
            let within = outline.nearest_within(&triangle, margin, g);
            let p = match within {
                Some(p) => {
                    report.on_outline += 1;
                    p
                }
                None => {
                    let Some(q) = outline.nearest(g) else {
                        report.at_barycentre += 1;
                        continue;
                    };
                    let p = triangle.clamp(q, margin);
                    report.clamped += 1;
                    let off = outline.distance([p.x, p.y]) / scale;
                    report.max_clamp_distance = report.max_clamp_distance.max(off);
                    p
                }
            };
            let [x1, x2, _] = triangle.coordinates(p);
            if x1.is_finite() && x2.is_finite() {
                u[d] = x1;
                u[d + 1] = x2;
            }
        }
        report
    }

    /// The mean length of the nodal edges at state `u` (1 without edges).
    pub fn mean_edge_length(&self, u: &[f64]) -> f64 {
        let edges = self.topology.edges();
        if edges.is_empty() {
            return 1.0;
        }
        let sum: f64 = edges
            .iter()
            .map(|e| {
                let [p, q] = e.nodes.map(|n| self.node_position(u, n as usize));
                (0..D).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt()
            })
            .sum();
        sum / edges.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_triangle() -> Barycentric {
        let corners = [
            Point::new(0.0, 0.0),
            Point::new(1.0, 0.0),
            Point::new(0.0, 1.0),
        ];
        Barycentric::new(corners).unwrap()
    }

    fn outline(segments: &[[[f64; 2]; 2]]) -> WoundOutline {
        WoundOutline {
            segments: segments.iter().map(|s| s.map(Point::from)).collect(),
        }
    }

    #[test]
    fn a_crossing_outline_takes_its_point_nearest_the_barycentre() {
        let t = unit_triangle();
        let g = Point::new(1.0 / 3.0, 1.0 / 3.0);
        let o = outline(&[[[0.5, -1.0], [0.5, 2.0]], [[0.5, 2.0], [3.0, 2.0]]]);
        let p = o.nearest_within(&t, XI_MARGIN, g).unwrap();
        assert!((p - Point::new(0.5, 1.0 / 3.0)).norm() < 1e-15, "{p}");
        let [l1, l2, l3] = t.coordinates(p);
        assert!(
            (l1 - 1.0 / 6.0).abs() < 1e-15 && (l2 - 0.5).abs() < 1e-15,
            "{l1} {l2}"
        );
        assert!((l3 - 1.0 / 3.0).abs() < 1e-15);
        assert!(o.distance([p.x, p.y]) < 1e-15);
        assert!((o.length() - 5.5).abs() < 1e-15);
    }

    #[test]
    fn an_outline_through_the_margin_only_is_clamped() {
        let t = unit_triangle();
        let g = Point::new(1.0 / 3.0, 1.0 / 3.0);
        // along the edge λ3 = 0.005 < XI_MARGIN: inside the triangle, not
        // in the admissible region
        let o = outline(&[[[-1.0, 0.005], [2.0, 0.005]]]);
        assert!(o.nearest_within(&t, XI_MARGIN, g).is_none());
        assert!(o.nearest_within(&t, 0.0, g).is_some());
        // a miss: the outline's point nearest g, (2, 1/3), clamped to the
        // admissible corner λ2 = 1 − 2 δ
        let o = outline(&[[[2.0, 0.0], [2.0, 1.0]]]);
        assert!(o.nearest_within(&t, XI_MARGIN, g).is_none());
        let q = o.nearest(g).unwrap();
        let p = t.clamp(q, XI_MARGIN);
        let corner = Point::new(1.0 - 2.0 * XI_MARGIN, XI_MARGIN);
        assert!((p - corner).norm() < 1e-15, "{p}");
        assert!(
            Barycentric::new([
                Point::new(0.0, 0.0),
                Point::new(1.0, 1.0),
                Point::new(2.0, 2.0)
            ])
            .is_none()
        );
    }
}
