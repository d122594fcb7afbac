//! The round-off floor of `‖g‖₂`: where Newton stops because no state
//! in `f64` has a smaller residual, and whether that stop is still an
//! equilibrium of the forces the problem asks to resolve ([`RESOLVED`]),
//! or stagnation far above the floor measured there ([`MEASURED_FLOOR`]).
//! Kept apart from the loop (`newton.rs`), which only asks these
//! questions.

use super::problem::Problem;
use super::report::SolveError;

/// The largest residual, relative to the gross force, that a stop at the
/// round-off floor ([`Stop::RoundOffFloor`](super::Stop::RoundOffFloor))
/// still reports as an equilibrium: four digits of the force balance. Above it — unless the
/// residual is itself the round-off of forces that vanish, `≤ 10⁴ ε` in
/// the program's force unit (a stress-free state) — the floor is
/// [`SolveError::Unresolved`]: e.g. a bar of stiffness `10¹⁵` between
/// coordinates of order 1 under a load of `0.1` turns the coordinates'
/// round-off into forces larger than the load, and the "equilibrium" it
/// stops at has no tension at all.
pub const RESOLVED: f64 = 1e-4;

/// What a stop at the round-off floor is measured against: the gross
/// force, the external loads, and the floor's estimate.
#[derive(Clone, Copy, Debug)]
pub(super) struct Floor {
    /// `‖Σ_e |g_e|‖₂` ([`Problem::force_scale`]).
    gross: Option<f64>,
    /// The loads' norm ([`Problem::load_scale`]).
    loads: Option<f64>,
    /// The floor's estimate ([`ROUND_OFF`]).
    estimate: f64,
}

impl Floor {
    /// Whether every force of the problem lies within the floor's
    /// estimate — a stress-free state, or a floppy network sheared: the
    /// forces vanish to what `f64` resolves.
    fn stress_free(&self) -> bool {
        self.gross.is_some_and(|g| g <= self.estimate)
    }
}

/// A stop at the round-off floor with residual `residual`: an equilibrium
/// unless the floor hides what the problem asks to resolve — its loads
/// (a residual above [`RESOLVED`] of them: the loads are lost in
/// round-off), or, with no loads, forces that do not vanish (a residual
/// above [`RESOLVED`] of the gross force, unless that itself lies within
/// the floor: [`Floor::stress_free`]). A problem driven by displacements
/// alone whose forces are all at the floor is an equilibrium whose forces
/// vanish to what `f64` resolves. A problem that reports no gross force
/// is taken at its word.
pub(super) fn at_floor(iteration: usize, residual: f64, floor: Floor) -> Result<(), SolveError> {
    let Some(gross) = floor.gross else {
        return Ok(());
    };
    let unresolved = match floor.loads {
        Some(loads) if loads > 0.0 => residual > RESOLVED * loads,
        Some(_) => residual > RESOLVED * gross && !floor.stress_free(),
        None => residual > RESOLVED * gross && residual > ROUND_OFF * f64::EPSILON,
    };
    if unresolved {
        return Err(SolveError::Unresolved {
            iteration,
            residual,
            gross,
        });
    }
    Ok(())
}

/// Whether the residual `g_x` at `x`, below the floor's `estimate`, is
/// round-off: the problem's forces all lie within the estimate
/// ([`Floor::stress_free`]), or the residual within [`MEASURED_FLOOR`]
/// of the floor measured there. The floor it is measured against if so.
pub(super) fn at_measured_floor<P: Problem + ?Sized>(
    problem: &mut P,
    x: &[f64],
    g_x: &[f64],
    (gross, estimate): (Option<f64>, f64),
    trial: &mut [f64],
    g_trial: &mut [f64],
) -> Option<Floor> {
    let floor = Floor {
        gross,
        loads: problem.load_scale(),
        estimate,
    };
    if floor.stress_free() {
        return Some(floor);
    }
    let residual = norm(g_x);
    let measured = measured_floor(problem, x, g_x, gross, trial, g_trial);
    (residual <= MEASURED_FLOOR * measured).then_some(floor)
}

/// A residual that stalls within this many measured floors (one residual
/// at coordinates moved by an ulp) is round-off: Newton stops there
/// ([`Stop::RoundOffFloor`](super::Stop::RoundOffFloor)). A residual that
/// stalls above it has stagnated ([`SolveError::Stagnated`]).
pub const MEASURED_FLOOR: f64 = 10.0;

/// The residual's round-off at `x`, measured: `‖g(x̃) − g(x)‖₂ + ε
/// gross`, with `x̃` every coordinate moved by one ulp of itself (`ε
/// |x_i|`, in a sign pattern unrelated to the DOFs' layout): how far the
/// coordinates' own round-off moves the residual, plus the summation's.
/// On S5 it lies 2–3 times above the smallest residual Newton reaches,
/// at the origin (8.5e-14) and 10³ cells away (1.6e-11). `g_x` is
/// `g(x)`; `trial` and `g_trial` are scratch. Costs one residual.
pub(super) fn measured_floor<P: Problem + ?Sized>(
    problem: &mut P,
    x: &[f64],
    g_x: &[f64],
    gross: Option<f64>,
    trial: &mut [f64],
    g_trial: &mut [f64],
) -> f64 {
    for (i, (t, &xi)) in trial.iter_mut().zip(x).enumerate() {
        // a sign pattern with no relation to the DOFs' layout
        let sign = if (i.wrapping_mul(2_654_435_761) >> 7) & 1 == 0 {
            1.0
        } else {
            -1.0
        };
        *t = xi + sign * f64::EPSILON * xi.abs();
    }
    problem.residual(trial, g_trial);
    let moved = g_trial
        .iter()
        .zip(g_x)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    moved + f64::EPSILON * gross.unwrap_or(0.0)
}

pub(super) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The round-off floor of `‖g‖₂`, in units of `ε (‖Σ_e |g_e|‖₂ +
/// ‖diag K‖₂ max|x_i|)`: forces that cancel at equilibrium are summed with
/// an error of a few ε of their magnitudes (the gross force), and each is
/// computed from coordinates whose round-off `ε |x|` a stiffness turns
/// into a force (a bar of length 1 at coordinate 10⁶ carries 10⁶ ε in its
/// strain).
pub const ROUND_OFF: f64 = 1e4;

/// The scale of the residual's round-off at `x` for a tangent whose
/// diagonal is `diagonal` of `values`, and the gross force `gross`.
pub(super) fn round_off_scale(
    gross: Option<f64>,
    values: &[f64],
    diagonal: &[usize],
    x: &[f64],
) -> f64 {
    let stiffness = diagonal
        .iter()
        .map(|&p| values[p] * values[p])
        .sum::<f64>()
        .sqrt();
    let position = x.iter().map(|v| v.abs()).fold(0.0f64, f64::max);
    gross.unwrap_or(0.0) + stiffness * position
}
