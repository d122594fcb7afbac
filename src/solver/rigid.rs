//! The rigid-body modes a model's constraints leave free — the
//! translations and rotations of the whole node set that move no
//! constrained DOF — for the checks and policies that come before Newton:
//! a net load along a free translation has no equilibrium at all (an
//! unsupported structure, [`crate::system::System::solve`]), and a load
//! whose moment about a free axis is not zero turns the structure about it
//! (a pendulum: a mechanism whose motion is a finite rotation,
//! [`crate::system::System::align_free_rotations`]).
//!
//! A rigid velocity field is `v(x) = t + ω × (x − c)` (in the plane
//! `ω × r = ω (−r_y, r_x)`): 3 parameters in 2D, 6 in 3D. A constraint on
//! component `k` of node `i` asks `v_k(x_i) = 0`, a linear equation in
//! `(t, ω)`; the free modes are the null space of those equations. The
//! positions are measured from the nodes' centroid `c` in units of their
//! RMS distance to it, so the equations and their null space are the same
//! whatever the model's position, orientation and size: a rotated or
//! translated geometry with its constraints gives the rotated axes.
//!
//! A free translation is a component no constraint names (a constraint
//! names coordinate components, so a free translation is a coordinate
//! direction). A free rotation is an axis `a` through a point `p` with
//! `v(x) = a × (x − p)` vanishing at every constrained DOF (in 3D a
//! combination of `t` and `ω` that is a screw, `a · t ≠ 0`, vanishes at no
//! point and is not reported: it cannot occur once a node is held).

use monolayer_elements::nalgebra::{DMatrix, SymmetricEigen, Vector3};

/// A free rotation: about the axis `axis` (unit; `(0, 0, 1)` in the
/// plane) through `point`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeRotation {
    /// The unit axis.
    pub axis: [f64; 3],
    /// A point of the axis (the one nearest the nodes' centroid).
    pub point: [f64; 3],
}

/// The rigid-body modes no constraint removes.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RigidModes {
    /// The node dimension (2 or 3; other dimensions have no modes here).
    pub dim: usize,
    /// The components `k` along which the whole node set translates freely.
    pub translations: Vec<usize>,
    /// The free rotations (at most 1 in 2D, 3 in 3D).
    pub rotations: Vec<FreeRotation>,
}

impl RigidModes {
    /// Whether none is free.
    pub fn is_empty(&self) -> bool {
        self.translations.is_empty() && self.rotations.is_empty()
    }

    /// The free modes in words: "translation along x, rotation about
    /// (1, 0, 0) through (0, 0, 0)", or "none".
    pub fn describe(&self) -> String {
        let mut parts: Vec<String> = self
            .translations
            .iter()
            .map(|&k| format!("translation along {}", component_name(k)))
            .collect();
        for r in &self.rotations {
            let [a, p] = [r.axis, r.point].map(|v| {
                let v = &v[..self.dim.max(2)];
                let text: Vec<String> = v.iter().map(|x| format!("{:.3}", x + 0.0)).collect();
                format!("({})", text.join(", "))
            });
            parts.push(if self.dim == 2 {
                format!("rotation about {p}")
            } else {
                format!("rotation about {a} through {p}")
            });
        }
        if parts.is_empty() {
            "none".into()
        } else {
            parts.join(", ")
        }
    }
}

/// "x", "y", "z" (or "component k").
pub fn component_name(k: usize) -> String {
    ["x", "y", "z"]
        .get(k)
        .map_or_else(|| format!("component {k}"), |s| s.to_string())
}

/// The free rigid modes of `n_nodes` nodes of dimension `dim` at the
/// positions `x` (node `i`'s component `k` at `x[dim · i + k]`) under the
/// constraints `constrained` (`(node, component)` pairs). A null-space
/// direction counts as free when the constraint equations move it by less
/// than `10⁻⁶` of their largest singular value (in the normalised
/// coordinates): a pin and a hold a node spacing apart in a model of 10⁶
/// spacings still remove a rotation.
pub fn free_rigid_modes(
    dim: usize,
    n_nodes: usize,
    x: &[f64],
    constrained: impl Iterator<Item = (usize, usize)>,
) -> RigidModes {
    let mut modes = RigidModes {
        dim,
        ..RigidModes::default()
    };
    if !(dim == 2 || dim == 3) || n_nodes == 0 {
        return modes;
    }
    let position = |i: usize| Vector3::from_fn(|k, _| if k < dim { x[dim * i + k] } else { 0.0 });
    let centroid = (0..n_nodes).map(position).sum::<Vector3<f64>>() / n_nodes as f64;
    let spread = ((0..n_nodes)
        .map(|i| (position(i) - centroid).norm_squared())
        .sum::<f64>()
        / n_nodes as f64)
        .sqrt();
    let scale = if spread > 0.0 && spread.is_finite() {
        spread
    } else {
        1.0
    };
    // (t, ω): dim + 1 unknowns in the plane, 6 in space
    let m = if dim == 2 { 3 } else { 6 };
    let mut gram = DMatrix::<f64>::zeros(m, m);
    let mut named = [false; 3];
    for (i, k) in constrained {
        if i >= n_nodes || k >= dim {
            continue;
        }
        named[k] = true;
        let r = (position(i) - centroid) / scale;
        let mut row = [0.0; 6];
        row[k] = 1.0;
        if dim == 2 {
            row[2] = if k == 0 { -r.y } else { r.x };
        } else {
            // e_k · (ω × r) = ω · (r × e_k)
            let e = Vector3::from_fn(|j, _| if j == k { 1.0 } else { 0.0 });
            let c = r.cross(&e);
            row[3..6].copy_from_slice(c.as_slice());
        }
        for a in 0..m {
            for b in 0..m {
                gram[(a, b)] += row[a] * row[b];
            }
        }
    }
    modes.translations = (0..dim).filter(|&k| !named[k]).collect();
    let eigen = SymmetricEigen::new(gram);
    let largest = eigen.eigenvalues.iter().fold(0.0f64, |a, &b| a.max(b));
    // singular values below 1e-6 of the largest: eigenvalues of AᵀA below 1e-12
    let free: Vec<usize> = (0..m)
        .filter(|&j| eigen.eigenvalues[j] <= 1e-12 * largest.max(1.0))
        .collect();
    if free.is_empty() {
        return modes;
    }
    let null = DMatrix::from_fn(m, free.len(), |r, c| eigen.eigenvectors[(r, free[c])]);
    // the rotational parts span the free axes
    let w = null.rows(dim, m - dim).into_owned();
    if dim == 2 {
        if w.norm() > 1e-6 {
            // a column with ω ≠ 0, scaled to ω = 1: v = t + (−r_y, r_x), about p
            let j = (0..w.ncols())
                .max_by(|&a, &b| w[(0, a)].abs().total_cmp(&w[(0, b)].abs()))
                .unwrap_or(0);
            let omega = w[(0, j)];
            let t = [null[(0, j)] / omega, null[(1, j)] / omega];
            // about q: v = (−(r_y − q_y), r_x − q_x), so t = (q_y, −q_x)
            let p = [-t[1], t[0]];
            let point = Vector3::new(centroid.x + scale * p[0], centroid.y + scale * p[1], 0.0);
            let axis = [0.0, 0.0, 1.0];
            if moves_a_node(n_nodes, &position, axis, point, scale) {
                modes.rotations.push(FreeRotation {
                    axis,
                    point: [point.x, point.y, 0.0],
                });
            }
        }
        return modes;
    }
    let ww = &w * w.transpose();
    let axes = SymmetricEigen::new(ww);
    for j in 0..3 {
        if axes.eigenvalues[j] <= 1e-12 {
            continue;
        }
        let a = Vector3::from_fn(|r, _| axes.eigenvectors[(r, j)]);
        // the null vector whose ω is a: least squares over the null space
        let z = w.clone().svd(true, true).solve(&a, 1e-12);
        let Ok(z) = z else { continue };
        let t = null.rows(0, 3) * &z;
        let t = Vector3::new(t[0], t[1], t[2]);
        if t.dot(&a).abs() > 1e-8 * (1.0 + t.norm()) {
            continue; // a screw: no fixed point
        }
        // t = −a × p with p ⊥ a: p = a × t
        let p = a.cross(&t);
        let point = centroid + p * scale;
        if !moves_a_node(n_nodes, &position, [a.x, a.y, a.z], point, scale) {
            continue;
        }
        modes.rotations.push(FreeRotation {
            axis: [a.x, a.y, a.z],
            point: [point.x, point.y, point.z],
        });
    }
    modes
}

/// Whether the rotation about `axis` through `point` moves any of the
/// nodes (by more than 10⁻⁹ of their spread per radian): a single node,
/// or nodes all on the axis, have no such mode.
fn moves_a_node(
    n_nodes: usize,
    position: &impl Fn(usize) -> Vector3<f64>,
    axis: [f64; 3],
    point: Vector3<f64>,
    scale: f64,
) -> bool {
    let a = Vector3::from(axis);
    (0..n_nodes).any(|i| a.cross(&(position(i) - point)).norm() > 1e-9 * scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_pins_in_space_leave_the_rotation_about_their_axis() {
        // a unit square of nodes in z = 0, pinned at (0,0,0) and (1,0,0)
        let x = [0., 0., 0., 1., 0., 0., 0., 1., 0., 1., 1., 0.];
        let pins = [0, 1].into_iter().flat_map(|i| (0..3).map(move |k| (i, k)));
        let modes = free_rigid_modes(3, 4, &x, pins);
        assert!(modes.translations.is_empty());
        assert_eq!(modes.rotations.len(), 1, "{modes:?}");
        let r = modes.rotations[0];
        assert!((r.axis[0].abs() - 1.0).abs() < 1e-12, "{r:?}");
        assert!(
            r.point[1].abs() < 1e-12 && r.point[2].abs() < 1e-12,
            "{r:?}"
        );
        // nothing constrained: 3 + 3 free
        let free = free_rigid_modes(3, 4, &x, std::iter::empty());
        assert_eq!((free.translations.len(), free.rotations.len()), (3, 3));
        // in the plane, one pin: the rotation about it
        let x2 = [2., 3., 4., 3., 2., 5.];
        let plane = free_rigid_modes(2, 3, &x2, [(0, 0), (0, 1)].into_iter());
        assert_eq!(plane.rotations.len(), 1);
        let p = plane.rotations[0].point;
        assert!(
            (p[0] - 2.0).abs() < 1e-12 && (p[1] - 3.0).abs() < 1e-12,
            "{p:?}"
        );
    }
}
