//! Seeded random local states of the built-in elements: well-shaped
//! triangles, vertices strictly inside them, parameters over decades.

use crate::geometry::{Vertex, Xi};
use crate::law::Elastic;
use crate::{
    CellArea, CellArea3, NodalBar, NodalBar3, NodalLoad, PointSpring3, VertexBar, VertexBar3,
    XiPenalty,
};
use rand::rngs::StdRng;
use rand::{Rng as _, SeedableRng};

/// The generator used for samples.
pub type Rng = StdRng;

/// A seeded generator.
pub fn rng(seed: u64) -> Rng {
    StdRng::seed_from_u64(seed)
}

fn log_uniform(r: &mut Rng, lo: f64, hi: f64) -> f64 {
    (r.random_range(lo.ln()..hi.ln())).exp()
}

/// A ξ strictly inside the triangle.
fn inner_xi(r: &mut Rng) -> [f64; 2] {
    loop {
        let (a, b) = (r.random_range(0.05..0.9), r.random_range(0.05..0.9));
        if a + b < 0.95 {
            return [a, b];
        }
    }
}

/// A nodal bar of length 0.3–2 with an elastic law.
pub fn nodal_bar(r: &mut Rng) -> (NodalBar, Vec<f64>) {
    let (l, t) = (
        r.random_range(0.3..2.0),
        r.random_range(0.0..std::f64::consts::TAU),
    );
    let x0 = [r.random_range(-1.0..1.0), r.random_range(-1.0..1.0)];
    let u = vec![x0[0] + l * t.cos(), x0[1] + l * t.sin(), x0[0], x0[1]];
    (
        NodalBar::new(Elastic::new(
            log_uniform(r, 0.01, 100.0),
            r.random_range(0.5..1.5),
        )),
        u,
    )
}

/// A nodal bar in space of length 0.3–2 in a random direction.
pub fn nodal_bar_3d(r: &mut Rng) -> (NodalBar3, Vec<f64>) {
    let l = r.random_range(0.3..2.0);
    let d = unit_vector(r);
    let x0: [f64; 3] = std::array::from_fn(|_| r.random_range(-1.0..1.0));
    let u = (0..3).map(|k| x0[k] + l * d[k]).chain(x0).collect();
    (
        NodalBar3::new(Elastic::new(
            log_uniform(r, 0.01, 100.0),
            r.random_range(0.5..1.5),
        )),
        u,
    )
}

/// A random unit vector of ℝ³.
fn unit_vector(r: &mut Rng) -> [f64; 3] {
    loop {
        let v: [f64; 3] = std::array::from_fn(|_| r.random_range(-1.0..1.0));
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if (0.2..1.0).contains(&n) {
            return v.map(|x| x / n);
        }
    }
}

/// A vertex bar across the shared edge (nodes 0, 1) of two perturbed
/// triangles (0, 1, 2) and (1, 0, 3); `relaxed` of its ends carry ξ DOFs.
pub fn vertex_bar(r: &mut Rng, relaxed: usize) -> (VertexBar, Vec<f64>) {
    let mut u: Vec<f64> = [0.0, 0.0, 1.0, 0.0, 0.5, 0.9, 0.5, -0.9]
        .iter()
        .map(|c| c + r.random_range(-0.15..0.15))
        .collect();
    let xi = |r: &mut Rng, k: usize, u: &mut Vec<f64>| {
        let p = inner_xi(r);
        if k < relaxed {
            let d = u.len() as u8;
            u.extend_from_slice(&p);
            Xi::Dof(d)
        } else {
            Xi::Fixed(p)
        }
    };
    let xi_i = xi(r, 0, &mut u);
    let xi_j = xi(r, 1, &mut u);
    let vi = Vertex {
        nodes: [0, 1, 2],
        xi: xi_i,
    };
    let vj = Vertex {
        nodes: [1, 0, 3],
        xi: xi_j,
    };
    let law = Elastic::new(log_uniform(r, 0.01, 100.0), r.random_range(0.2..1.0));
    (VertexBar::new(vi, vj, law), u)
}

/// [`vertex_bar`] on a bent sheet in space: the two triangles folded
/// about their shared edge and tilted out of the plane.
pub fn vertex_bar_3d(r: &mut Rng, relaxed: usize) -> (VertexBar3, Vec<f64>) {
    let (bar, u2) = vertex_bar(r, relaxed);
    let fold: f64 = r.random_range(-0.6..0.6);
    let mut u = Vec::with_capacity(u2.len() + 4);
    for k in 0..4 {
        let (x, y) = (u2[2 * k], u2[2 * k + 1]);
        // fold about the x axis (the shared edge 0–1 lies near it)
        u.extend([x, y * fold.cos(), y.abs() * fold.sin() + 0.1 * x]);
    }
    u.extend_from_slice(&u2[8..]);
    let remap = |xi: Xi| match xi {
        Xi::Dof(d) => Xi::Dof(d + 4),
        fixed => fixed,
    };
    let [vi, vj] = bar.ends.map(|v| Vertex {
        nodes: v.nodes,
        xi: remap(v.xi),
    });
    (VertexBar3::new(vi, vj, bar.law), u)
}

/// [`cell_area`] on a curved cap in space: the ring lifted onto
/// `z = c (x² + y²)` and tilted.
pub fn cell_area_3d(r: &mut Rng, p: f64) -> (CellArea3, Vec<f64>) {
    let (cell, u2) = cell_area(r, p);
    let nodes = 1 + cell.ring.len();
    let c = r.random_range(-0.4..0.4);
    let mut u = Vec::with_capacity(u2.len() + nodes);
    for k in 0..nodes {
        let (x, y) = (u2[2 * k], u2[2 * k + 1]);
        u.extend([x, y + 0.2 * x, c * (x * x + y * y)]);
    }
    let shift = nodes as u8;
    u.extend_from_slice(&u2[2 * nodes..]);
    let ring = cell
        .ring
        .iter()
        .map(|v| Vertex {
            nodes: v.nodes,
            xi: match v.xi {
                Xi::Dof(d) => Xi::Dof(d + shift),
                fixed => fixed,
            },
        })
        .collect();
    let probe = CellArea3::new(ring, 1.0, 0.0);
    let a = probe.area(&u);
    let cell = CellArea3::new(
        probe.ring,
        log_uniform(r, 0.01, 100.0),
        a * r.random_range(0.7..1.3),
    );
    (cell, u)
}

/// A polygon of 3–12 plain nodes around the origin.
pub fn polygon_area(r: &mut Rng) -> (CellArea, Vec<f64>) {
    let m = r.random_range(3..=12usize);
    let mut u = Vec::with_capacity(2 * m);
    for k in 0..m {
        let t = (k as f64 + r.random_range(-0.2..0.2)) * std::f64::consts::TAU / m as f64;
        let rad = r.random_range(0.8..1.2);
        u.extend_from_slice(&[rad * t.cos(), rad * t.sin()]);
    }
    let a = CellArea::polygon(m, 1.0, 0.0).area(&u);
    (
        CellArea::polygon(m, log_uniform(r, 0.01, 100.0), a * r.random_range(0.7..1.3)),
        u,
    )
}

/// A cell: node 0 surrounded by a ring of 4–12 nodes, its ring of triangle
/// vertices counter-clockwise; each vertex relaxed with probability `p`.
pub fn cell_area(r: &mut Rng, p: f64) -> (CellArea, Vec<f64>) {
    let m = r.random_range(4..=12usize);
    let mut u = vec![r.random_range(-0.1..0.1), r.random_range(-0.1..0.1)];
    for k in 0..m {
        let t = (k as f64 + r.random_range(-0.2..0.2)) * std::f64::consts::TAU / m as f64;
        let rad = r.random_range(0.8..1.2);
        u.extend_from_slice(&[rad * t.cos(), rad * t.sin()]);
    }
    let mut ring = Vec::with_capacity(m);
    for k in 0..m {
        let (a, b) = (1 + k as u8, 1 + ((k + 1) % m) as u8);
        let xi = if r.random_bool(p) {
            let d = u.len() as u8;
            u.extend_from_slice(&inner_xi(r));
            Xi::Dof(d)
        } else {
            Xi::Fixed(inner_xi(r))
        };
        ring.push(Vertex {
            nodes: [0, a, b],
            xi,
        });
    }
    let probe = CellArea::new(ring.clone(), 1.0, 0.0);
    let a = probe.area(&u);
    let cell = CellArea::new(
        ring,
        log_uniform(r, 0.01, 100.0),
        a * r.random_range(0.7..1.3),
    );
    (cell, u)
}

/// A ξ-penalty with `λ_ξ` over 1e-4–1e2, with a bound (κ over 1–1e4,
/// margin 0.05) at a state inside or outside its triangle, so that the
/// bound is active at some samples and not at others.
pub fn xi_penalty(r: &mut Rng) -> (XiPenalty, Vec<f64>) {
    let prev = inner_xi(r);
    let penalty = XiPenalty::new(log_uniform(r, 1e-4, 1e2), prev);
    let penalty = if r.random_bool(0.75) {
        penalty.with_bound(log_uniform(r, 1.0, 1e4), 0.05)
    } else {
        penalty
    };
    let u = vec![r.random_range(-0.3..1.0), r.random_range(-0.3..1.0)];
    (penalty, u)
}

/// A spring to a point in space.
pub fn point_spring_3d(r: &mut Rng) -> (PointSpring3, Vec<f64>) {
    let anchor: [f64; 3] = std::array::from_fn(|_| r.random_range(-1.0..1.0));
    let u = (0..3).map(|_| r.random_range(-2.0..2.0)).collect();
    (PointSpring3::new(log_uniform(r, 0.01, 100.0), anchor), u)
}

/// A nodal load.
pub fn nodal_load(r: &mut Rng) -> (NodalLoad, Vec<f64>) {
    let f = [r.random_range(-2.0..2.0), r.random_range(-2.0..2.0)];
    (
        NodalLoad::new(f),
        vec![r.random_range(-5.0..5.0), r.random_range(-5.0..5.0)],
    )
}
