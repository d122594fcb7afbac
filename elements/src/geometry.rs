//! Geometric pieces with exact derivatives: interpolated vertices, the
//! length of a segment between two vertices, the signed area of a ring.
//!
//! A vertex of the hybrid model lies at a parametric point of its triangle,
//! `y = ξ1 x_a + ξ2 x_b + (1 − ξ1 − ξ2) x_c`. With ξ fixed, `y` is linear in
//! the nodal DOFs and its Jacobian is a constant interpolation matrix; with ξ
//! relaxed, ξ is two more local DOFs and `y` is bilinear. The functions here
//! map vertex-space derivatives (`∂s/∂y`, `∂²s/∂y∂y`) of a piece `s` to
//! local-DOF derivatives, including the second-order ξ–x terms.
//!
//! Local DOF layout: node slot `a` owns DOFs `2a, 2a+1`; a relaxed vertex
//! names the DOF of its `ξ1` (its `ξ2` follows).

use crate::ad::Scalar;

/// The parametric coordinates of a vertex: fixed values, or local DOFs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Xi {
    /// `ξ` is a parameter (default: the barycentre `(1/3, 1/3)`).
    Fixed([f64; 2]),
    /// `ξ` is relaxed: `ξ1` is local DOF `d`, `ξ2` is DOF `d + 1`.
    Dof(u8),
}

impl Xi {
    /// The barycentre, `ξ = (1/3, 1/3)`.
    pub const BARYCENTRE: Xi = Xi::Fixed([1.0 / 3.0, 1.0 / 3.0]);
}

/// A vertex: a point of the triangle of local node slots `nodes = [a, b, c]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vertex {
    /// Local node slots `a, b, c` of the vertex's triangle.
    pub nodes: [u8; 3],
    /// Its parametric coordinates.
    pub xi: Xi,
}

impl Vertex {
    /// The highest local DOF index this vertex reads, plus one.
    pub fn dof_extent(&self) -> usize {
        let n = self
            .nodes
            .iter()
            .map(|&a| 2 * a as usize + 2)
            .max()
            .unwrap_or(0);
        match self.xi {
            Xi::Fixed(_) => n,
            Xi::Dof(d) => n.max(d as usize + 2),
        }
    }

    /// The vertex position for any scalar.
    #[inline]
    pub fn position<D: Scalar>(&self, u: &[D]) -> [D; 2] {
        let [a, b, c] = self.nodes.map(|s| 2 * s as usize);
        let (x1, x2) = match self.xi {
            Xi::Fixed([p, q]) => (D::from(p), D::from(q)),
            Xi::Dof(d) => (u[d as usize], u[d as usize + 1]),
        };
        let x3 = -x1 - x2 + 1.0;
        [
            x1 * u[a] + x2 * u[b] + x3 * u[c],
            x1 * u[a + 1] + x2 * u[b + 1] + x3 * u[c + 1],
        ]
    }

    /// The vertex's Jacobian `∂y/∂u` at `u` as a short list of columns.
    #[inline]
    pub fn jacobian(&self, u: &[f64]) -> Jacobian {
        let [a, b, c] = self.nodes.map(|s| 2 * s as usize);
        let mut j = Jacobian {
            idx: [0; 8],
            col: [[0.0; 2]; 8],
            len: 6,
        };
        let [w1, w2] = match self.xi {
            Xi::Fixed(p) => p,
            Xi::Dof(d) => [u[d as usize], u[d as usize + 1]],
        };
        let w = [w1, w2, 1.0 - w1 - w2];
        for (k, (&dof, &wk)) in [a, b, c].iter().zip(&w).enumerate() {
            j.idx[2 * k] = dof;
            j.col[2 * k] = [wk, 0.0];
            j.idx[2 * k + 1] = dof + 1;
            j.col[2 * k + 1] = [0.0, wk];
        }
        if let Xi::Dof(d) = self.xi {
            let d = d as usize;
            j.idx[6] = d;
            j.col[6] = [u[a] - u[c], u[a + 1] - u[c + 1]];
            j.idx[7] = d + 1;
            j.col[7] = [u[b] - u[c], u[b + 1] - u[c + 1]];
            j.len = 8;
        }
        j
    }

    /// Adds `Σ_c gy_c ∂²y_c/∂u∂u` to `h` (`n × n`): the ξ–x cross terms of a
    /// relaxed vertex (none when ξ is fixed: `y` is then linear in `u`).
    #[inline]
    pub fn add_second_order(&self, gy: [f64; 2], h: &mut [f64], n: usize) {
        if let Xi::Dof(d) = self.xi {
            let d = d as usize;
            let [a, b, c] = self.nodes.map(|s| 2 * s as usize);
            for comp in 0..2 {
                for (xi_dof, node, sign) in
                    [(d, a, 1.0), (d, c, -1.0), (d + 1, b, 1.0), (d + 1, c, -1.0)]
                {
                    let v = sign * gy[comp];
                    h[xi_dof * n + node + comp] += v;
                    h[(node + comp) * n + xi_dof] += v;
                }
            }
        }
    }
}

/// `cᵀ B` for a 2-vector `c` and a 2×2 `B` (row-major).
#[inline]
fn row_times(c: [f64; 2], b: [[f64; 2]; 2]) -> [f64; 2] {
    [
        c[0] * b[0][0] + c[1] * b[1][0],
        c[0] * b[0][1] + c[1] * b[1][1],
    ]
}

/// The Jacobian `∂y/∂u` of a point `y` (a vertex, or a difference of two)
/// as at most `N` columns: column `col[k]` is `∂y/∂u[idx[k]]`, no index
/// twice.
#[derive(Clone, Copy, Debug)]
pub struct Jacobian<const N: usize = 8> {
    idx: [usize; N],
    col: [[f64; 2]; N],
    len: usize,
}

impl Jacobian {
    /// The Jacobian of `y_self − y_other`: the columns merged by local DOF
    /// (a node both vertices' triangles share appears once).
    pub fn difference(&self, other: &Jacobian) -> Jacobian<16> {
        let mut d = Jacobian {
            idx: [0; 16],
            col: [[0.0; 2]; 16],
            len: self.len,
        };
        d.idx[..self.len].copy_from_slice(&self.idx[..self.len]);
        d.col[..self.len].copy_from_slice(&self.col[..self.len]);
        for k in 0..other.len {
            let c = other.col[k];
            // each Jacobian's own indices are distinct: only `self`'s repeat
            match self.idx[..self.len].iter().position(|&i| i == other.idx[k]) {
                Some(p) => d.col[p] = [d.col[p][0] - c[0], d.col[p][1] - c[1]],
                None => {
                    d.idx[d.len] = other.idx[k];
                    d.col[d.len] = [-c[0], -c[1]];
                    d.len += 1;
                }
            }
        }
        d
    }
}

impl<const N: usize> Jacobian<N> {
    /// `out += Jᵀ v`.
    #[inline]
    pub fn add_transpose_times(&self, v: [f64; 2], out: &mut [f64]) {
        for k in 0..self.len {
            let c = self.col[k];
            out[self.idx[k]] += c[0] * v[0] + c[1] * v[1];
        }
    }

    /// `h += selfᵀ P self` for a symmetric 2×2 `P` (`h` is `n × n`): each
    /// pair of columns once, mirrored.
    #[inline]
    pub fn add_congruence(&self, p: [[f64; 2]; 2], h: &mut [f64], n: usize) {
        for a in 0..self.len {
            let c = self.col[a];
            let r = row_times(c, p);
            let ia = self.idx[a];
            h[ia * n + ia] += r[0] * c[0] + r[1] * c[1];
            for b in a + 1..self.len {
                let d = self.col[b];
                let v = r[0] * d[0] + r[1] * d[1];
                let ib = self.idx[b];
                h[ia * n + ib] += v;
                h[ib * n + ia] += v;
            }
        }
    }

    /// `h += selfᵀ B other + otherᵀ Bᵀ self` for a 2×2 block `B`
    /// (row-major), `h` is `n × n`: each product once, written to both
    /// places.
    #[inline]
    pub fn add_block_and_transpose(
        &self,
        b: [[f64; 2]; 2],
        other: &Jacobian<N>,
        h: &mut [f64],
        n: usize,
    ) {
        for k in 0..self.len {
            let r = row_times(self.col[k], b);
            if r == [0.0, 0.0] {
                continue;
            }
            let ik = self.idx[k];
            for l in 0..other.len {
                let d = other.col[l];
                let v = r[0] * d[0] + r[1] * d[1];
                let il = other.idx[l];
                h[ik * n + il] += v;
                h[il * n + ik] += v;
            }
        }
    }

    /// `h += selfᵀ B other` for a 2×2 block `B` (row-major), `h` is `n × n`.
    #[inline]
    pub fn add_block(&self, b: [[f64; 2]; 2], other: &Jacobian<N>, h: &mut [f64], n: usize) {
        for k in 0..self.len {
            let r = row_times(self.col[k], b);
            if r == [0.0, 0.0] {
                continue;
            }
            let row = &mut h[self.idx[k] * n..self.idx[k] * n + n];
            for l in 0..other.len {
                let d = other.col[l];
                row[other.idx[l]] += r[0] * d[0] + r[1] * d[1];
            }
        }
    }
}

/// Length of the segment between two vertices and its exact gradient in
/// local DOFs (`ds`: `n`, overwritten).
pub fn segment_length_gradient(vi: &Vertex, vj: &Vertex, u: &[f64], ds: &mut [f64]) -> f64 {
    ds.fill(0.0);
    let [yi, yj] = [vi.position(u), vj.position(u)];
    let d = [yi[0] - yj[0], yi[1] - yj[1]];
    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let e = [d[0] / l, d[1] / l];
    vi.jacobian(u).add_transpose_times(e, ds);
    vj.jacobian(u).add_transpose_times([-e[0], -e[1]], ds);
    l
}

/// Signed area of a ring and its exact gradient in local DOFs (`ds`: `n`,
/// overwritten).
pub fn ring_area_gradient(ring: &[Vertex], u: &[f64], ds: &mut [f64]) -> f64 {
    ds.fill(0.0);
    let m = ring.len();
    let mut y = [[0.0; 2]; crate::MAX_DOFS / 2];
    for (yk, v) in y.iter_mut().zip(ring) {
        *yk = v.position(u);
    }
    let mut twice = 0.0;
    for k in 0..m {
        let (prev, next) = ((k + m - 1) % m, (k + 1) % m);
        twice += cross_from(y[0], y[k], y[next]);
        let gy = [
            0.5 * (y[next][1] - y[prev][1]),
            0.5 * (y[prev][0] - y[next][0]),
        ];
        ring[k].jacobian(u).add_transpose_times(gy, ds);
    }
    0.5 * twice
}

/// Length of the segment between two vertices, with its exact gradient and
/// Hessian in local DOFs (`ds`: `n`, `d2s`: `n × n`, both overwritten).
/// Returns `(l, e)` with `e` the unit vector from `vj` to `vi`.
pub fn segment_length(vi: &Vertex, vj: &Vertex, u: &[f64], ds: &mut [f64], d2s: &mut [f64]) -> f64 {
    let n = ds.len();
    ds.fill(0.0);
    d2s.fill(0.0);
    let [yi, yj] = [vi.position(u), vj.position(u)];
    let d = [yi[0] - yj[0], yi[1] - yj[1]];
    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let e = [d[0] / l, d[1] / l];
    // d = y_i − y_j, with Jacobian D = J_i − J_j over both vertices' DOFs
    let jd = vi.jacobian(u).difference(&vj.jacobian(u));
    jd.add_transpose_times(e, ds);
    // ∂²l/∂d∂d = (I − e eᵀ)/l, so the first-order part is Dᵀ (I − e eᵀ) D / l
    let p = [
        [(1.0 - e[0] * e[0]) / l, -e[0] * e[1] / l],
        [-e[0] * e[1] / l, (1.0 - e[1] * e[1]) / l],
    ];
    jd.add_congruence(p, d2s, n);
    vi.add_second_order(e, d2s, n);
    vj.add_second_order([-e[0], -e[1]], d2s, n);
    l
}

/// `(a − o) × (b − o)`: the shoelace term taken relative to a point of the
/// ring, so that the area of a ring far from the origin loses nothing to
/// cancellation (translation by 10⁶ would otherwise cost ~10⁻⁴ of it).
#[inline]
fn cross_from<D: Scalar>(o: [D; 2], a: [D; 2], b: [D; 2]) -> D {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Signed area of a closed ring of vertices (counter-clockwise positive) by
/// the shoelace formula relative to its first vertex, for any scalar.
pub fn ring_area<D: Scalar>(ring: &[Vertex], u: &[D]) -> D {
    let o = ring[0].position(u);
    let mut twice = D::from(0.0);
    let mut prev = o;
    for v in &ring[1..] {
        let y = v.position(u);
        twice += cross_from(o, prev, y);
        prev = y;
    }
    twice * 0.5
}

/// Signed area of a ring with its exact gradient and Hessian in local DOFs
/// (`ds`: `n`, `d2s`: `n × n`, both overwritten).
pub fn ring_area_derivatives(ring: &[Vertex], u: &[f64], ds: &mut [f64], d2s: &mut [f64]) -> f64 {
    let n = ds.len();
    ds.fill(0.0);
    d2s.fill(0.0);
    let m = ring.len();
    let mut y = [[0.0; 2]; crate::MAX_DOFS / 2];
    for (yk, v) in y.iter_mut().zip(ring) {
        *yk = v.position(u);
    }
    let mut twice = 0.0;
    // ∂²A/∂y_k∂y_(k+1) = ½ [[0, 1], [−1, 0]]
    let b = [[0.0, 0.5], [-0.5, 0.0]];
    // Jacobians are computed as the loop reaches them (two alive at a time).
    let first = ring[0].jacobian(u);
    let mut jac_k = first;
    for k in 0..m {
        let (prev, next) = ((k + m - 1) % m, (k + 1) % m);
        let jac_next = if next == 0 {
            first
        } else {
            ring[next].jacobian(u)
        };
        twice += cross_from(y[0], y[k], y[next]);
        let gy = [
            0.5 * (y[next][1] - y[prev][1]),
            0.5 * (y[prev][0] - y[next][0]),
        ];
        jac_k.add_transpose_times(gy, ds);
        jac_k.add_block_and_transpose(b, &jac_next, d2s, n);
        ring[k].add_second_order(gy, d2s, n);
        jac_k = jac_next;
    }
    0.5 * twice
}
