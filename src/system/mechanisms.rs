//! What a system does about the rigid-body modes its constraints leave
//! free, before Newton's first iteration (issue 37 item 3): a net load
//! along a free translation is refused as an unsupported structure (no
//! state balances it), and a load's moment about a free axis is taken up
//! by turning the structure about the axis as a rigid body, exactly — the
//! pendulum's motion, a finite rotation, is what Newton's linearised steps
//! do worst (each a straight line tangent to the circle: 375 trust-region
//! iterations for the 20 × 20 hanging sheet, none converged in 2 000 at
//! 50 × 50). [`System::solve_mechanism`] is the policy for mechanisms:
//! the turn, then Newton with the shift re-anchored ([`Proximal`]).

use super::System;
use crate::solver::{
    ConvergenceTest, Newton, NewtonOptions, NewtonReport, Observer, Progress, Proximal, RigidModes,
    SolveError, component_name, free_rigid_modes,
};
use monolayer_elements::nalgebra::{Rotation3, Unit, Vector3};

/// What [`System::solve_mechanism`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct MechanismReport {
    /// Newton's report (from the turned start).
    pub newton: NewtonReport,
    /// The angles (rad) the structure was turned by about its free axes
    /// before Newton ([`System::align_free_rotations`]); empty when no
    /// turn lowered the energy.
    pub turned: Vec<f64>,
    /// Re-anchorings of the shifted steps ([`Proximal`]).
    pub sweeps: usize,
}

/// The relative agreement, with the fitted `C − A cos θ − B sin θ`, that
/// the energy at the turned state must meet for the turn to count as
/// rigid ([`System::align_free_rotations`]): an element that resists the
/// rotation (a spring to the ground, a surface) breaks the sinusoid.
const SINUSOID: f64 = 1e-6;

impl System {
    /// The rigid-body modes the constraints leave free at the state `u`
    /// ([`free_rigid_modes`]; positions from `u`'s nodal DOFs).
    pub fn free_rigid_modes(&self, u: &[f64]) -> RigidModes {
        let dofs = *self.model.dofs();
        let constrained = self
            .constraints
            .fixed_dofs()
            .filter_map(move |d| dofs.node_of(d));
        free_rigid_modes(dofs.dim(), dofs.n_nodes(), u, constrained)
    }

    /// Refuses a structure its supports do not hold, before any iteration:
    /// when the constraints leave a translation along component `k` free
    /// and the net force along it, `F = Σ_i g_{i,k}` at `u`, exceeds the
    /// residual tolerance at `u` in the mode's unit norm (`|F| / √N` over
    /// the `N` nodes — no state can then meet the tolerance), and
    /// translating the whole structure by its RMS size leaves `F` as it is
    /// (to 10⁻⁶: no element resists the translation — no spring to the
    /// ground, no surface), the error names the force, the direction and
    /// every free rigid mode, and says to hold a node. A free network whose
    /// loads balance is not refused (its rigid modes are zero-energy modes
    /// Newton copes with), nor a moment about a free axis (a pendulum: it
    /// turns to balance, [`System::align_free_rotations`]). Costs nothing
    /// when no translation is free, a residual otherwise (two if the force
    /// exceeds the tolerance).
    pub(super) fn check_supported<C: ConvergenceTest + ?Sized>(
        &self,
        u: &[f64],
        test: &C,
    ) -> Result<(), SolveError> {
        let modes = self.free_rigid_modes(u);
        if modes.translations.is_empty() {
            return Ok(());
        }
        let dofs = *self.model.dofs();
        let (dim, nodes) = (dofs.dim(), dofs.n_nodes());
        let mut g = vec![0.0; u.len()];
        let mut gross = vec![0.0; u.len()];
        self.assembler
            .assemble(&self.model, u, &mut g, Some(&mut gross), None);
        let free = self.assembler.free();
        let free_norm = |v: &[f64]| {
            free.global()
                .iter()
                .map(|&d| v[d as usize].powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let progress = Progress {
            iteration: 0,
            residual_norm: free_norm(&g),
            gross_norm: Some(free_norm(&gross)),
            last_step: f64::INFINITY,
        };
        let tolerance = test.residual_tolerance(&progress);
        let tolerance = if tolerance.is_finite() {
            tolerance
        } else {
            1e-10 * progress.gross_norm.unwrap_or(0.0)
        };
        let net = |g: &[f64], k: usize| (0..nodes).map(|i| g[dim * i + k]).sum::<f64>();
        for &k in &modes.translations {
            let force = net(&g, k);
            let per_mode = force.abs() / (nodes as f64).sqrt();
            if per_mode <= tolerance || per_mode.is_nan() {
                continue;
            }
            // does anything resist the translation? move by the model's size
            let size = rms_size(u, dim, nodes);
            let mut moved = u.to_vec();
            (0..nodes).for_each(|i| moved[dim * i + k] += size);
            let after = net(&self.residual(&moved), k);
            if (after - force).abs() <= 1e-6 * force.abs() {
                return Err(SolveError::Unsupported {
                    force: force.abs(),
                    direction: component_name(k),
                    tolerance,
                    free_modes: modes.describe(),
                });
            }
        }
        Ok(())
    }

    /// Turns the structure at `u` as a rigid body about each axis its
    /// constraints leave free ([`System::free_rigid_modes`]) to the angle
    /// of least energy, and returns the angles turned. Along a rigid
    /// rotation `R_θ` the internal energy does not change and a dead load's
    /// potential is a sinusoid, so the energy is `C − A cos θ − B sin θ`:
    /// three energies (at 0, π/2, π) give `A`, `B`, `C` and the minimum
    /// `θ* = atan2(B, A)`, exact however far it is (the hanging sheet
    /// turns by −π/2 about its pins' axis). The turn is kept when the
    /// energy there falls below the start's (by more than its round-off)
    /// and meets the fit to `SINUSOID` of its amplitude — an element that
    /// resists the rotation, or a load that follows it, breaks the fit and
    /// the state is left as it was. Constrained DOFs keep their values
    /// (they lie on the axis). Several free axes (a single pin in space)
    /// are taken one after the other, twice over. Rotation- and
    /// translation-invariant: the axes and angles are the geometry's.
    /// Costs nothing without a free rotation, four energies per axis
    /// otherwise.
    pub fn align_free_rotations(&self, u: &mut [f64]) -> Vec<f64> {
        if u.len() != self.model.ndofs() {
            return Vec::new();
        }
        self.constraints.apply(u);
        let modes = self.free_rigid_modes(u);
        let dofs = *self.model.dofs();
        let (dim, nodes) = (dofs.dim(), dofs.n_nodes());
        let sweeps = if modes.rotations.len() > 1 { 2 } else { 1 };
        let mut turned = Vec::new();
        let mut trial = u.to_vec();
        for _ in 0..sweeps {
            for r in &modes.rotations {
                let axis = Unit::new_normalize(Vector3::from(r.axis));
                let point = Vector3::from(r.point);
                let energy_at = |theta: f64, out: &mut Vec<f64>| {
                    let rotation = Rotation3::from_axis_angle(&axis, theta);
                    out.copy_from_slice(u);
                    for i in 0..nodes {
                        let x = Vector3::from_fn(|k, _| if k < dim { u[dim * i + k] } else { 0.0 });
                        let y = point + rotation * (x - point);
                        for k in 0..dim {
                            out[dim * i + k] = y[k];
                        }
                    }
                    self.constraints.apply(out);
                    self.energy(out)
                };
                let e0 = self.energy(u);
                let (half, full) = (
                    energy_at(std::f64::consts::FRAC_PI_2, &mut trial),
                    energy_at(std::f64::consts::PI, &mut trial),
                );
                let c = 0.5 * (e0 + full);
                let (a, b) = (c - e0, c - half);
                let amplitude = a.hypot(b);
                let theta = b.atan2(a);
                if !(amplitude.is_finite() && amplitude > 0.0 && theta.abs() > 1e-9) {
                    continue;
                }
                let e = energy_at(theta, &mut trial);
                let slack = 10.0 * f64::EPSILON * e0.abs().max(amplitude);
                let fits = (e - (c - amplitude)).abs() <= SINUSOID * amplitude + slack;
                if fits && e < e0 - slack {
                    u.copy_from_slice(&trial);
                    turned.push(theta);
                }
            }
        }
        turned
    }

    /// The policy for mechanisms: [`System::solve`] after the unsupported
    /// check, from the start turned about its free axes
    /// ([`System::align_free_rotations`]), with the shifted steps
    /// re-anchored ([`Proximal`]: the rotation-invariant proximal
    /// regularisation, kept until it carries nothing). The hanging sheet
    /// of bars pinned at two corners (tests/mechanisms.rs): from the flat
    /// horizontal state it converges in 7 iterations at 20 × 20 and 6 at
    /// 50 × 50, the pins carrying the weight to 8e-14 and 2e-13, where
    /// the trust region needs 375 iterations at 20 × 20 and fails at
    /// 50 × 50. On error `u` holds the last accepted iterate.
    pub fn solve_mechanism<O: Observer + ?Sized>(
        &mut self,
        u: &mut [f64],
        options: &NewtonOptions,
        observer: &mut O,
    ) -> Result<MechanismReport, SolveError> {
        if let Some((name, value, why)) = options.first_invalid() {
            return Err(SolveError::InvalidOption { name, value, why });
        }
        self.check_state(u)?;
        self.constraints.apply(u);
        self.check_supported(u, &options.tolerances)?;
        let turned = self.align_free_rotations(u);
        let mut x = self.free_start(u)?;
        let linear = Proximal::new(&mut self.linear, self.assembler.pattern());
        let mut newton = Newton::from_options(linear, options);
        let mut problem = super::ModelProblem::new(&self.model, &self.assembler, u);
        let result = newton.solve(&mut problem, &mut x, observer);
        let sweeps = newton.linear.sweeps;
        self.assembler.free().scatter(&x, u);
        result.map(|newton| MechanismReport {
            newton,
            turned,
            sweeps,
        })
    }
}

/// The RMS distance of the nodes from their centroid (1 if it is 0).
fn rms_size(u: &[f64], dim: usize, nodes: usize) -> f64 {
    if nodes == 0 {
        return 1.0;
    }
    let mut centroid = vec![0.0; dim];
    for i in 0..nodes {
        for k in 0..dim {
            centroid[k] += u[dim * i + k] / nodes as f64;
        }
    }
    let spread = ((0..nodes)
        .map(|i| {
            (0..dim)
                .map(|k| (u[dim * i + k] - centroid[k]).powi(2))
                .sum::<f64>()
        })
        .sum::<f64>()
        / nodes as f64)
        .sqrt();
    if spread > 0.0 && spread.is_finite() {
        spread
    } else {
        1.0
    }
}
