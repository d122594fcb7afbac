//! What a Newton solve tells: every iteration to an [`Observer`], why a
//! converged solve stopped ([`Stop`]) and how it went ([`NewtonReport`]),
//! and why a failed one failed ([`SolveError`]) — the vocabulary the loop
//! (`newton.rs`) and its callers share.

/// One Newton iteration as seen by an [`Observer`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iteration {
    /// 0 for the initial state, then 1, 2, …
    pub iteration: usize,
    /// Energy at the iterate.
    pub energy: f64,
    /// `‖g‖₂` at the iterate.
    pub residual_norm: f64,
    /// `‖δ‖₂` of the Newton direction taken from here (0 once converged).
    pub step_norm: f64,
    /// The line search's step fraction `α` (1 for a full Newton step).
    pub step_length: f64,
    /// The diagonal shift the factorisation needed (0 if positive definite).
    pub shift: f64,
}

/// Receives every Newton iteration.
pub trait Observer {
    /// Called once per iterate, after its step was chosen.
    fn iteration(&mut self, it: &Iteration);

    /// Whether to stop now, asked before each iteration after the first:
    /// `true` ends the solve with [`SolveError::Cancelled`], the state at
    /// the last accepted iterate (an interrupt from the user, a deadline).
    /// Default: never.
    fn cancelled(&mut self) -> bool {
        false
    }
}

impl Observer for () {
    fn iteration(&mut self, _: &Iteration) {}
}

impl Observer for Vec<Iteration> {
    fn iteration(&mut self, it: &Iteration) {
        self.push(*it);
    }
}

impl<F: FnMut(&Iteration)> Observer for F {
    fn iteration(&mut self, it: &Iteration) {
        self(it)
    }
}

/// Why a converged solve stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The convergence test was met.
    Converged,
    /// `‖g‖₂` a thousand times below its tolerance, whatever the step
    /// test says: on a nearly singular tangent the last step can wander in
    /// a soft direction at round-off level without moving the residual.
    FarBelowTolerance,
    /// `‖g‖₂` met its tolerance but stagnated (did not halve over the last
    /// step) and the next step would change the energy by less than its
    /// round-off: a soft, nearly singular direction.
    SoftDirection,
    /// `‖g‖₂` reached the round-off floor of the residual (see
    /// [`ROUND_OFF`](super::ROUND_OFF): three iterations in a row did not halve the smallest
    /// `‖g‖₂` seen below it, or no step fraction decreased the energy
    /// there) before the convergence test was met: the tolerance asked lies
    /// below what `f64` resolves. A floor above [`RESOLVED`](super::RESOLVED) of the gross
    /// force is not an equilibrium but [`SolveError::Unresolved`].
    RoundOffFloor,
    /// `‖g‖₂` met its tolerance and the step test was not met by the last
    /// step, but is by the next one, estimated from the residual's
    /// contraction over the last step (`‖δ‖ ‖g_k‖ / ‖g_(k−1)‖`): the step
    /// is not taken. Unlike a threshold on the residual alone, this does
    /// not depend on the residual's round-off floor, which grows with the
    /// coordinates (a model far from the origin would otherwise take an
    /// iteration more than the same model at it).
    NextStepBelowTolerance,
}

/// How a converged solve went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonReport {
    /// Newton iterations taken (0 if the start was already converged).
    pub iterations: usize,
    /// Final energy.
    pub energy: f64,
    /// Final `‖g‖₂`.
    pub residual_norm: f64,
    /// The gross force `‖Σ_e |g_e|‖₂` of the last tangent assembly, if the
    /// problem provides one.
    pub force_scale: Option<f64>,
    /// Why it stopped.
    pub stop: Stop,
    /// Iterations whose tangent needed a diagonal shift.
    pub shifted_iterations: usize,
    /// Iterations whose line search cut the step.
    pub cut_iterations: usize,
    /// Iterations that assembled and factorised a fresh tangent (all of
    /// them for full Newton; fewer when
    /// [`NewtonOptions::keep_factorization`](super::NewtonOptions::keep_factorization) kept one).
    pub factorizations: usize,
    /// Negative eigenvalues of the last factorised tangent, if the linear
    /// solver reports its inertia ([`super::SparseLdlt`]).
    pub negative_eigenvalues: Option<usize>,
}

/// Why a solve failed. The state is left at the last accepted iterate.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The iteration limit was reached.
    #[error("Newton did not converge in {iterations} iterations: {unmet}")]
    NotConverged {
        /// Iterations taken.
        iterations: usize,
        /// Last residual norm.
        residual: f64,
        /// The residual tolerance (∞ without a residual test).
        tolerance: f64,
        /// Which criterion failed, in words.
        unmet: String,
    },
    /// The energy, residual, tangent or step held NaN or infinity.
    #[error(
        "non-finite {what} at Newton iteration {iteration} (a zero-length bar, a degenerate cell, or a bad parameter)"
    )]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// At which iteration.
        iteration: usize,
    },
    /// The tangent could not be factorised even with a diagonal shift.
    #[error(
        "singular tangent at Newton iteration {iteration}: no diagonal shift made it positive definite"
    )]
    SingularTangent {
        /// At which iteration.
        iteration: usize,
    },
    /// No step fraction decreased the energy.
    #[error(
        "line search failed at Newton iteration {iteration}: no step down to α = {min_step:.0e} decreases the energy (‖g‖ = {residual:.3e})"
    )]
    LineSearchFailed {
        /// At which iteration.
        iteration: usize,
        /// The residual norm there.
        residual: f64,
        /// The smallest fraction tried.
        min_step: f64,
    },
    /// No trial shift of the trust region decreased the energy.
    #[error(
        "trust region failed at Newton iteration {iteration}: {trials} trial steps, none decreased the energy (‖g‖ = {residual:.3e}); try newton.trust_region = false (the line search) or a smaller load step"
    )]
    TrustRegionFailed {
        /// At which iteration.
        iteration: usize,
        /// The residual norm there.
        residual: f64,
        /// The trials (factorisations) made.
        trials: usize,
    },
    /// The state handed to a solve is not one value per DOF.
    #[error("the state has {given} values but the model has {expected} DOFs")]
    StateLength {
        /// The model's DOFs.
        expected: usize,
        /// Values given.
        given: usize,
    },
    /// An option of [`NewtonOptions`](super::NewtonOptions) is out of range.
    #[error("Newton option `{name}` = {value} is out of range (expected {why})")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// The soft modes of a penalised solve could not be found.
    #[error("soft modes: {0}")]
    Modes(String),
    /// The linear solver was analysed for another pattern.
    #[error("the linear solver was analysed for another sparsity pattern")]
    PatternMismatch,
    /// The observer asked to stop ([`Observer::cancelled`]).
    #[error("cancelled before Newton iteration {iteration}")]
    Cancelled {
        /// The iteration that was not started.
        iteration: usize,
    },
    /// `‖g‖₂` stopped falling far above the round-off floor: three
    /// iterations did not halve it, where the floor measured there
    /// ([`MEASURED_FLOOR`](super::MEASURED_FLOOR)) says a residual this
    /// large is no round-off. The state is not an equilibrium.
    #[error(
        "Newton stagnated at iteration {iteration}: ‖g‖ = {residual:.3e} did not halve in {stalled} iterations, {:.1e} times the round-off floor measured there ({floor:.1e}), so this is no equilibrium; try {}",
        .residual / .floor,
        if *.trust_region { "smaller load steps (more steps, or a smaller tissue.dt)" } else { "newton.trust_region = true, or smaller load steps" }
    )]
    Stagnated {
        /// At which iteration.
        iteration: usize,
        /// The residual norm there.
        residual: f64,
        /// The measured floor.
        floor: f64,
        /// Iterations since `‖g‖₂` last halved.
        stalled: usize,
        /// Whether the solve had a trust region (the message then does
        /// not propose one).
        trust_region: bool,
    },
    /// The round-off floor lies above [`RESOLVED`](super::RESOLVED) of the gross force: the
    /// stiffness times the coordinates' round-off is of the order of the
    /// forces themselves, so no state in `f64` is an equilibrium of them.
    #[error(
        "Newton reached its round-off floor at iteration {iteration} with ‖g‖ = {residual:.3e}, {:.1e} of the gross force {gross:.3e}: the forces are below what double precision resolves here (the stiffness times the coordinates' round-off); rescale the problem (lengths near 1, stiffnesses near the forces)",
        .residual / .gross
    )]
    Unresolved {
        /// At which iteration.
        iteration: usize,
        /// The residual norm there.
        residual: f64,
        /// The gross force `‖Σ_e |g_e|‖₂`.
        gross: f64,
    },
    /// A penalised solve ([`crate::system::System::solve_penalised`])
    /// whose penalised state is not an equilibrium of the unpenalised
    /// energy, and no polish from it reached one: the penalty is kept, so
    /// the state is not reported as an equilibrium.
    #[error(
        "the penalised state is not an equilibrium: the unpenalised ‖g‖ = {residual:.3e} > {tolerance:.3e} with the penalty carrying {penalty_force:.3e}, and polishing it away failed ({polish}); the soft modes move too far for the penalty (a mechanism): try System::solve_mechanism, or smaller load steps"
    )]
    Unbalanced {
        /// The unpenalised `‖g‖₂` at the penalised state.
        residual: f64,
        /// Its tolerance there.
        tolerance: f64,
        /// The penalty's force `‖p_r V Vᵀ (x − x₀)‖` there.
        penalty_force: f64,
        /// Why the last polish failed.
        polish: String,
    },
    /// A loaded structure that its supports do not hold: the net load
    /// along a rigid translation that no constraint and no element
    /// resists is the same at every state, so no state is balanced.
    #[error(
        "unsupported structure: a net force of {force:.3e} along the free rigid translation ({direction}) that no support removes ({tolerance:.3e} allowed), the same at every state; free rigid modes: {free_modes}; hold or pin a node in that direction (BarNetworkN::hold / pin, or a support in the scene), or balance the loads"
    )]
    Unsupported {
        /// `|Σ_i g_i · t|` over the nodes, the net force along `t`.
        force: f64,
        /// The translation `t`, e.g. "x" or "z".
        direction: String,
        /// The residual tolerance at the start (what the force along the
        /// translation, per node-normalised mode, exceeds).
        tolerance: f64,
        /// Every rigid mode the constraints leave free, in words.
        free_modes: String,
    },
}
