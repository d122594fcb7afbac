//! A solve with the tangent's soft modes penalised (MODEL.md §13), that
//! never reports a penalised state as an equilibrium (issue 37 item 4):
//! the penalty is a means to reach the neighbourhood of an equilibrium of
//! a network with zero-energy modes, and it is polished away after — a
//! state the penalty still holds is [`SolveError::Unbalanced`].

use super::{ModelProblem, System};
use crate::solver::{
    ModePenalty, NewtonOptions, NewtonReport, Observer, Penalised, PenalisedSolver, Problem,
    Progress, SoftModes, SolveError, newton, soft_modes,
};

/// How [`System::solve_penalised`] reached its equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Polish {
    /// No mode was soft: a plain solve, no penalty.
    NoPenalty,
    /// The penalised state was polished to an equilibrium of the
    /// unpenalised energy by plain Newton with the caller's options.
    Plain {
        /// Its iterations.
        iterations: usize,
    },
    /// Plain Newton failed from the penalised state, and the policy for
    /// mechanisms ([`System::solve_mechanism`]: the free axes turned, the
    /// shift re-anchored) reached the equilibrium: from the penalised
    /// state, or, where that failed too, from the solve's start (the
    /// penalty had led nowhere near it).
    Mechanism {
        /// Its iterations.
        iterations: usize,
        /// Whether it started from the solve's start.
        from_start: bool,
    },
}

/// What [`System::solve_penalised`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct PenalisedReport {
    /// Newton's report over the penalised solve and its polish
    /// (iterations, shifted, cut and factorisations summed; energy,
    /// residual and stop those of the polish: of the unpenalised problem).
    pub newton: NewtonReport,
    /// The soft modes penalised (none: a plain solve).
    pub modes: SoftModes,
    /// The penalty's force `‖p_r V Vᵀ (x − x₀)‖` at the penalised state:
    /// what that state departed from an equilibrium of the unpenalised
    /// energy (0 without modes).
    pub force: f64,
    /// The unpenalised `‖g‖₂` at the penalised state, before the polish.
    pub penalised_residual: f64,
    /// The unpenalised `‖g‖₂` at the returned state (met Newton's test).
    pub residual: f64,
    /// How the penalty was polished away.
    pub polish: Polish,
    /// Conjugate-gradient iterations over all penalised Newton steps.
    pub cg_iterations: usize,
    /// Newton steps whose CG stopped at negative curvature (an indefinite
    /// `K + p_r VVᵀ`: a descent direction, not the Newton step).
    pub truncated: usize,
}

/// `a`'s counts plus `b`'s, the rest `b`'s: a solve in two parts.
fn chained(a: &NewtonReport, b: NewtonReport) -> NewtonReport {
    NewtonReport {
        iterations: a.iterations + b.iterations,
        shifted_iterations: a.shifted_iterations + b.shifted_iterations,
        cut_iterations: a.cut_iterations + b.cut_iterations,
        factorizations: a.factorizations + b.factorizations,
        ..b
    }
}

impl System {
    /// Solves for equilibrium with the soft modes of the tangent at `u` —
    /// its eigenvectors with eigenvalue below `penalty.threshold` —
    /// penalised from `u` (MODEL.md §13, [`crate::solver::modes`]): for
    /// networks with zero-energy modes (bars on a curved surface,
    /// mechanisms). The modes are found once, at the start; with none,
    /// this is [`System::solve`] ([`Polish::NoPenalty`]).
    ///
    /// The penalised state is not an equilibrium of the energy (the
    /// penalty holds it), so it is polished: plain Newton with `options`
    /// from it ([`Polish::Plain`]), and where that fails (not cancelled)
    /// the policy for mechanisms ([`System::solve_mechanism`],
    /// [`Polish::Mechanism`]) from it, then from the start.
    /// The returned state always met Newton's test on the unpenalised
    /// residual ([`PenalisedReport::residual`]); where no polish does,
    /// the error is [`SolveError::Unbalanced`] (the unpenalised residual
    /// and the penalty's force at the penalised state, left in `u`). On
    /// S4's first step the penalised state is 1.2e-5 of a reaction away
    /// from the equilibrium and the plain polish takes a step or two; on
    /// the flat sheet hanging from two corners (398 soft modes) the
    /// penalised state carries none of the weight (Σ R_z / W − 1 = 0.995,
    /// which the solve used to return as converged), neither polish
    /// converges from it, and the policy for mechanisms from the start
    /// reaches the hanging equilibrium.
    pub fn solve_penalised<O: Observer + ?Sized>(
        &mut self,
        u: &mut [f64],
        options: &NewtonOptions,
        penalty: &ModePenalty,
        observer: &mut O,
    ) -> Result<PenalisedReport, SolveError> {
        if let Some((name, value, why)) = options.first_invalid() {
            return Err(SolveError::InvalidOption { name, value, why });
        }
        let mut x = self.free_start(u)?;
        self.check_supported(u, &options.tolerances)?;
        let mut problem = ModelProblem::new(&self.model, &self.assembler, u);
        let mut g = vec![0.0; x.len()];
        let mut values = vec![0.0; self.assembler.nnz()];
        problem.residual_tangent(&x, &mut g, &mut values);
        let modes = soft_modes(
            problem.pattern(),
            &values,
            problem.diagonal(),
            penalty.threshold,
            penalty.max_modes,
        )
        .map_err(|e| SolveError::Modes(e.to_string()))?;
        if modes.is_empty() {
            let newton = newton(&mut problem, &mut x, &mut self.linear, options, observer);
            self.assembler.free().scatter(&x, u);
            return newton.map(|newton| PenalisedReport {
                residual: newton.residual_norm,
                penalised_residual: newton.residual_norm,
                newton,
                modes,
                force: 0.0,
                polish: Polish::NoPenalty,
                cg_iterations: 0,
                truncated: 0,
            });
        }
        let pattern = self.assembler.pattern();
        let mut linear = PenalisedSolver::new(&mut self.linear, pattern, &modes, penalty.penalty);
        let x0 = x.clone();
        let mut penalised = Penalised::new(&mut problem, &modes, penalty.penalty, &x0);
        let result = newton(&mut penalised, &mut x, &mut linear, options, observer);
        let force = penalised.force_at(&x);
        let (cg_iterations, truncated) = (linear.cg_iterations, linear.truncated);
        let first = match result {
            Ok(report) => report,
            Err(e) => {
                self.assembler.free().scatter(&x, u);
                return Err(e);
            }
        };
        // the unpenalised residual at the penalised state, and its tolerance
        problem.residual_tangent(&x, &mut g, &mut values);
        let penalised_residual = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        let tolerance = crate::solver::ConvergenceTest::residual_tolerance(
            &options.tolerances,
            &Progress {
                iteration: 0,
                residual_norm: penalised_residual,
                gross_norm: problem.force_scale(),
                last_step: f64::INFINITY,
            },
        );
        let at = x.clone();
        let report = |newton: NewtonReport, polish| PenalisedReport {
            residual: newton.residual_norm,
            newton,
            modes: modes.clone(),
            force,
            penalised_residual,
            polish,
            cg_iterations,
            truncated,
        };
        // the polish: plain Newton with the caller's options
        let plain = newton(&mut problem, &mut x, &mut self.linear, options, observer);
        self.assembler.free().scatter(&x, u);
        let failed = match plain {
            Ok(polished) => {
                let iterations = polished.iterations;
                return Ok(report(
                    chained(&first, polished),
                    Polish::Plain { iterations },
                ));
            }
            Err(e) => e,
        };
        // then the policy for mechanisms, from the penalised state and
        // from the start
        // (not after a cancellation: no new solve once asked to stop)
        let cancelled = matches!(failed, SolveError::Cancelled { .. });
        let mut failed = format!("plain Newton: {failed}");
        let retries: &[(&Vec<f64>, bool)] = if cancelled {
            &[]
        } else {
            &[(&at, false), (&x0, true)]
        };
        for &(from, from_start) in retries {
            self.assembler.free().scatter(from, u);
            match self.solve_mechanism(u, options, observer) {
                Ok(polished) => {
                    let iterations = polished.newton.iterations;
                    return Ok(report(
                        chained(&first, polished.newton),
                        Polish::Mechanism {
                            iterations,
                            from_start,
                        },
                    ));
                }
                Err(e) => {
                    let whence = if from_start { "the start" } else { "it" };
                    failed += &format!("; the mechanism policy from {whence}: {e}");
                }
            }
        }
        self.assembler.free().scatter(&at, u);
        Err(SolveError::Unbalanced {
            residual: penalised_residual,
            tolerance,
            penalty_force: force,
            polish: failed,
        })
    }
}
