//! The bending (angle) element of a fibre: three consecutive nodes
//! `i – j – k` along it, an energy that penalises the angle between its two
//! bars — what stiffens a fibre network (a Mikado network) against the
//! free rotation of its bars about their cross-links.

use crate::ad::Scalar;
use crate::element::Element;

/// The bending of a fibre at its node `j` between the bars `i – j` and
/// `j – k` in the plane, local DOFs `[x_i, y_i, x_j, y_j, x_k, y_k]`.
///
/// With the bars' unit directions `â = (x_j − x_i)/‖x_j − x_i‖` and
/// `b̂ = (x_k − x_j)/‖x_k − x_j‖`, `θ` the signed angle from `â` to `b̂`
/// (0 for a straight fibre) and `θ₀` its rest value, the energy is
///
/// ```text
/// W = κ (1 − cos(θ − θ₀)) / ℓ̄ = κ ‖R(θ₀) â − b̂‖² / (2 ℓ̄),
/// ```
///
/// `R(θ₀)` the rotation by `θ₀` and `ℓ̄` the mean rest length of the two
/// bars — the discrete elastica: `1 − cos φ = φ²/2 + O(φ⁴)`, so for small
/// angles `W ≈ ½ κ ((θ − θ₀)/ℓ̄)² ℓ̄`, a bending stiffness `κ` times the
/// squared change of curvature over the length `ℓ̄` the node stands for.
/// Written as a squared distance the energy has no cancellation (`1 − cos`
/// loses every digit below `|θ − θ₀| ≈ 10⁻⁸`, which the trust region's
/// decrease ratio would read as noise), and it is smooth wherever both
/// bars have a length, straight fibres included, where (with `θ₀ = 0`)
/// energy and residual vanish; it is `2π`-periodic, so no branch of the
/// angle is ever chosen. It depends on the two directions only: invariant
/// under translations and rotations (a rotation commutes with `R(θ₀)` in
/// the plane) and under stretching either bar. A rest angle lets a fibre
/// with a kink (two crossings merged into one node) start stress-free.
///
/// Residual and tangent come from AD of this energy (6 DOFs: 21
/// hyper-dual evaluations an element).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FibreBend {
    /// The bending stiffness `κ ≥ 0` (energy × length).
    pub kappa: f64,
    /// The mean rest length `ℓ̄ > 0` of the two bars.
    pub length: f64,
    /// The rest angle `θ₀` (rad, from `â` to `b̂` counter-clockwise; 0 for
    /// a fibre straight at rest).
    pub rest_angle: f64,
}

impl FibreBend {
    /// A bending element of stiffness `kappa` over the mean rest length
    /// `length`, straight at rest (not validated: `kappa ≥ 0` and `length
    /// > 0` finite are the caller's to ensure).
    pub fn new(kappa: f64, length: f64) -> Self {
        Self {
            kappa,
            length,
            rest_angle: 0.0,
        }
    }

    /// [`FibreBend::new`] with the rest angle of the local state `u`: the
    /// element is stress-free there.
    pub fn at_rest(kappa: f64, length: f64, u: &[f64]) -> Self {
        Self {
            kappa,
            length,
            rest_angle: Self::angle(u),
        }
    }

    /// The signed angle `θ ∈ (−π, π]` from `â` to `b̂` at the local state
    /// `u`.
    pub fn angle(u: &[f64]) -> f64 {
        let a = [u[2] - u[0], u[3] - u[1]];
        let b = [u[4] - u[2], u[5] - u[3]];
        (a[0] * b[1] - a[1] * b[0]).atan2(a[0] * b[0] + a[1] * b[1])
    }
}

impl Element for FibreBend {
    fn name(&self) -> &'static str {
        "fibre_bend"
    }

    fn ndofs(&self) -> usize {
        6
    }

    fn energy<S: Scalar>(&self, u: &[S]) -> S {
        let a = [u[2] - u[0], u[3] - u[1]];
        let b = [u[4] - u[2], u[5] - u[3]];
        let na = (a[0] * a[0] + a[1] * a[1]).sqrt();
        let nb = (b[0] * b[0] + b[1] * b[1]).sqrt();
        let (s, c) = self.rest_angle.sin_cos();
        let (s, c) = (S::from(s), S::from(c));
        // R(θ₀) â − b̂
        let d0 = (c * a[0] - s * a[1]) / na - b[0] / nb;
        let d1 = (s * a[0] + c * a[1]) / na - b[1] / nb;
        (d0 * d0 + d1 * d1) * S::from(0.5 * self.kappa / self.length)
    }

    fn save_state(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(&[self.kappa, self.length, self.rest_angle]);
    }

    fn restore_state(
        &mut self,
        from: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        [self.kappa, self.length, self.rest_angle] = from.take_array("fibre bend")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{Bounds, check_states};

    /// A bent, stretched fibre at a few angles, a small one and a nearly
    /// folded one included.
    fn states() -> Vec<Vec<f64>> {
        let mut out = Vec::new();
        for (k, theta) in [1e-4, 0.05, 0.4, 1.3, 2.5, 3.0].into_iter().enumerate() {
            let (la, lb) = (0.7 + 0.1 * k as f64, 1.3 - 0.05 * k as f64);
            let phi = 0.3 * k as f64 - 0.8;
            let (xj, yj) = (0.2 + 0.1 * k as f64, -0.4);
            out.push(vec![
                xj - la * phi.cos(),
                yj - la * phi.sin(),
                xj,
                yj,
                xj + lb * (phi + theta).cos(),
                yj + lb * (phi + theta).sin(),
            ]);
        }
        out
    }

    #[test]
    fn tangent_matches_ad_and_finite_differences() {
        let e = FibreBend::new(1e-3, 0.9);
        let states = states();
        let report = check_states("fibre bend", states.iter().map(|u| (&e, u.as_slice())));
        assert!(report.passes(&Bounds::default()), "{report}");
        // the energy at the states is κ(1 − cos θ)/ℓ̄ = 2κ sin²(θ/2)/ℓ̄ (to
        // 1e-10: the states' coordinates carry 1e-16 of round-off, 1e-12 of
        // θ = 1e-4)
        for (u, theta) in states.iter().zip([1e-4, 0.05, 0.4, 1.3, 2.5, 3.0]) {
            let w = e.energy(u.as_slice());
            let expected = 1e-3 * 2.0 * (0.5f64 * theta).sin().powi(2) / 0.9;
            assert!((w / expected - 1.0).abs() < 1e-10, "θ = {theta}: {w}");
            let angle = FibreBend::angle(u);
            assert!((angle / theta - 1.0).abs() < 1e-10, "θ = {theta}: {angle}");
            // with a rest angle: stress-free there, κ(1 − cos(θ − θ₀))/ℓ̄
            let kinked = FibreBend::at_rest(1e-3, 0.9, u);
            let (mut g, mut h) = ([0.0; 6], [0.0; 36]);
            let w0 = kinked.evaluate(crate::EvalPath::Fast, u, &mut g, &mut h);
            assert!(
                w0 <= 1e-30 && g.iter().all(|x| x.abs() <= 1e-15),
                "{w0} {g:?}"
            );
            let other = FibreBend {
                rest_angle: theta - 0.3,
                ..kinked
            };
            let expected = 1e-3 * 2.0 * 0.15f64.sin().powi(2) / 0.9;
            let w = other.energy(u.as_slice());
            assert!((w / expected - 1.0).abs() < 1e-9, "θ = {theta}: {w}");
        }
        let kinked: Vec<FibreBend> = [-2.0, 0.5, 3.1]
            .into_iter()
            .map(|rest_angle| FibreBend { rest_angle, ..e })
            .collect();
        let report = check_states(
            "fibre bend with a rest angle",
            kinked.iter().zip(&states).map(|(e, u)| (e, u.as_slice())),
        );
        assert!(report.passes(&Bounds::default()), "{report}");
    }

    #[test]
    fn a_straight_fibre_has_no_energy_nor_residual() {
        let e = FibreBend::new(2.0, 1.0);
        // unequal bars along (3, 4)/5
        let u = [0.1, 0.2, 0.1 + 0.6, 0.2 + 0.8, 0.1 + 2.1, 0.2 + 2.8];
        let (mut g, mut h) = ([0.0; 6], [0.0; 36]);
        let w = e.evaluate(crate::EvalPath::Fast, &u, &mut g, &mut h);
        assert!(w.abs() <= 1e-30, "W = {w}");
        assert!(g.iter().all(|x| x.abs() <= 1e-14), "g = {g:?}");
        // the tangent is that of ½κθ²/ℓ̄: moving the middle node across the
        // fibre by δ bends it by θ = δ/1 + δ/2.5 (bars of lengths 1 and
        // 2.5), so nᵀHn = κ/ℓ̄ (1/1 + 1/2.5)²
        let n = [-0.8, 0.6];
        let hnn: f64 = (0..2)
            .flat_map(|a| (0..2).map(move |b| (a, b)))
            .map(|(a, b)| n[a] * h[6 * (2 + a) + 2 + b] * n[b])
            .sum();
        let expected = 2.0 * (1.0f64 + 1.0 / 2.5).powi(2);
        assert!((hnn / expected - 1.0).abs() < 1e-12, "{hnn} vs {expected}");
    }

    #[test]
    fn rigid_motions_do_not_change_the_energy() {
        let e = FibreBend::new(0.3, 1.1);
        for u in states() {
            let w = e.energy(u.as_slice());
            for (angle, shift) in [(0.7, [3.0, -2.0]), (-2.9, [10.0, 5.0]), (1.5, [0.0, 0.0])] {
                let (s, c) = f64::sin_cos(angle);
                let moved: Vec<f64> = u
                    .chunks(2)
                    .flat_map(|p| {
                        [
                            c * p[0] - s * p[1] + shift[0],
                            s * p[0] + c * p[1] + shift[1],
                        ]
                    })
                    .collect();
                let wm = e.energy(moved.as_slice());
                assert!(
                    (wm / w - 1.0).abs() <= 1e-9,
                    "{w} → {wm} (rotated by {angle})"
                );
            }
        }
    }
}
