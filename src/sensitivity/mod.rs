//! Forward parameter sensitivities of a whole run: `du/dp`, the reactions'
//! and the energies' derivatives at every converged step, for scalar scene
//! parameters `p` (docs/SENSITIVITY.md).
//!
//! A run's state is history-dependent: step `n+1`'s equilibrium
//! `g(u_(n+1); p, h_n) = 0` depends on `p` directly and through the
//! history `h_n` (rest lengths of the rate laws, `ξ_prev`) every step
//! before committed. Differentiating the equilibrium gives, per step,
//!
//! ```text
//! K u̇ = −(∂g/∂p + ∂g/∂h · ḣ_n)        (free DOFs; u̇ = 0 at constrained ones)
//! ḣ_(n+1) = ∂Φ/∂u · u̇ + ∂Φ/∂p + ∂Φ/∂h · ḣ_n   (Φ: what commit sets)
//! ```
//!
//! with `K` the tangent at the converged state. Both right-hand sides come
//! from the elements by forward AD with the parameter as the dual
//! direction ([`monolayer_elements::Element::residual_sensitivity`],
//! [`monolayer_elements::Element::history_sensitivity`]; a power law's
//! `dL_(n+1)/dp` through its local Newton). The reactions' derivative is
//! `ġ = K_full u̇ + ∂g/∂p + ∂g/∂h · ḣ_n` at the constrained DOFs, an
//! energy's `Σ_e g_e · u̇_e + ∂W_e/∂p`.
//!
//! `K` is factorised once per step at the converged state by a Cholesky
//! analysed once per pattern ([`Tracker`] keeps it): Newton's own last
//! factor is of the iterate before the converged one (and modified Newton
//! keeps older ones), so it would make `u̇` inexact by Newton's last step;
//! the extra factorisation costs what one Newton iteration's does, and each
//! parameter then one solve. A tangent that needs a shift to factorise (not
//! positive definite) is an error: the sensitivity of a non-minimum is not
//! defined.
//!
//! Fixed topology only: a step whose model is not the one before (a
//! remodelling, an ablation's new model) ends the sensitivities there,
//! said plainly ([`Tracker::stopped`]).

mod observer;
mod params;
mod scenes;

pub use observer::{ColumnDerivatives, SensitivityObserver, SensitivityRow, SensitivityTable};
pub use params::{ParamSpec, SetSelector, parse_keys};
pub use scenes::{SensitivityFailure, plain_run_seconds, sensitivities};

use crate::model::Model;
use crate::solver::SparseCholesky;
use crate::system::System;
use monolayer_elements::{EvalPath, Param, SensitivityError};

/// A sensitivity run that cannot go on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SensitivityRunError {
    /// An element gives no sensitivity (it does not opt in, or has no such
    /// parameter).
    #[error("sensitivity of `{key}`, set '{set}': {source}")]
    Element {
        /// The parameter's key.
        key: String,
        /// The set.
        set: String,
        /// Why.
        source: SensitivityError,
    },
    /// No set of the model carries the parameter.
    #[error(
        "sensitivity of `{key}`: no element set of the model is {what} (the sets are: {sets}); \
         name a set the scene has"
    )]
    NoSet {
        /// The key.
        key: String,
        /// The set it selects.
        what: String,
        /// The model's sets.
        sets: String,
    },
    /// The tangent at a converged state is not positive definite.
    #[error(
        "step {step}: the tangent at the converged state is not positive definite (it needed a \
         shift {shift:e}): the sensitivity of a state that is not a minimum is not defined"
    )]
    Indefinite {
        /// The step.
        step: usize,
        /// The shift the factorisation needed.
        shift: f64,
    },
    /// The linear solver could not analyse the tangent's pattern.
    #[error("the sensitivities' linear solver: {0}")]
    Linear(String),
}

/// The derivatives of one step in one parameter.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepDerivatives {
    /// `du/dp` at every DOF (0 at constrained ones).
    pub u_dot: Vec<f64>,
    /// The residual's total derivative `dg/dp` at every DOF: the
    /// reactions' derivative at constrained ones, 0 at free ones (where
    /// equilibrium holds it).
    pub g_dot: Vec<f64>,
    /// `dW/dp` of each element set of the model, in its order.
    pub set_energy_dot: Vec<f64>,
}

/// One parameter tracked through a run: its history tangent per set.
struct Tracked {
    spec: ParamSpec,
    history: Vec<Vec<f64>>,
}

/// The sensitivities of a run in its parameters, advanced step by step at
/// each converged state ([`Tracker::step`], before the commit).
pub struct Tracker {
    tracked: Vec<Tracked>,
    /// The model's fingerprint (its sets, their elements' DOFs) the
    /// history tangents are laid out for.
    fingerprint: Option<u64>,
    /// The fingerprint of the model the run starts with, when known: a
    /// first step whose model differs (remodelled inside it) has none.
    initial: Option<u64>,
    linear: Option<SparseCholesky>,
    stopped: Option<String>,
    /// Whether every set was asked once whether it opts in.
    checked: bool,
}

/// A fingerprint of a model's connectivity: its DOF count, its sets' names
/// and every element's DOFs (FNV-1a).
fn fingerprint(model: &Model) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        h ^= x;
        h = h.wrapping_mul(0x0100_0000_01b3);
    };
    eat(model.ndofs() as u64);
    for g in model.groups() {
        g.name().bytes().for_each(|b| eat(u64::from(b)));
        eat(g.len() as u64);
        for k in 0..g.len() {
            g.dofs(k).iter().for_each(|&d| eat(u64::from(d)));
        }
    }
    h
}

impl Tracker {
    /// A tracker of `params`, none of whose history moved yet (the
    /// initial state does not depend on the parameters: bars are built
    /// stress-free at it).
    pub fn new(params: Vec<ParamSpec>) -> Self {
        Self {
            tracked: params
                .into_iter()
                .map(|spec| Tracked {
                    spec,
                    history: Vec::new(),
                })
                .collect(),
            fingerprint: None,
            initial: None,
            linear: None,
            stopped: None,
            checked: false,
        }
    }

    /// The same, told the model the run starts with (its first step's
    /// model must be that one: a first step remodelled inside has no
    /// derivatives either).
    pub fn starting_with(mut self, model: &Model) -> Self {
        self.initial = Some(fingerprint(model));
        self
    }

    /// The parameters, in order.
    pub fn params(&self) -> impl Iterator<Item = &ParamSpec> {
        self.tracked.iter().map(|t| &t.spec)
    }

    /// Why the sensitivities stopped before the run's end (the first step
    /// whose model changed), if they did.
    pub fn stopped(&self) -> Option<&str> {
        self.stopped.as_deref()
    }

    /// The derivatives at the converged state `u` of step `step` in every
    /// parameter, and the history tangents moved forward (call once per
    /// step, before the commit). `Ok(None)` once the model changed (see
    /// [`Tracker::stopped`]).
    pub fn step(
        &mut self,
        step: usize,
        system: &System,
        u: &[f64],
    ) -> Result<Option<Vec<StepDerivatives>>, SensitivityRunError> {
        if self.stopped.is_some() {
            return Ok(None);
        }
        let model = system.model();
        let print = fingerprint(model);
        match self.fingerprint.or(self.initial) {
            Some(f) if f != print => {
                self.stopped = Some(format!(
                    "the model changed at step {step} (a remodelling or an ablation): \
                     sensitivities across a change of model are not computed (docs/SENSITIVITY.md)"
                ));
                return Ok(None);
            }
            Some(_) if self.fingerprint.is_some() => {}
            _ => {
                self.fingerprint = Some(print);
                let linear = SparseCholesky::new(system.assembler().pattern())
                    .map_err(|e| SensitivityRunError::Linear(e.to_string()))?;
                self.linear = Some(linear);
                for t in &mut self.tracked {
                    check_selects(&t.spec, model)?;
                    t.history = model.groups().iter().map(|_| Vec::new()).collect();
                }
            }
        }
        // the tangent at the converged state, factorised once
        let assembler = system.assembler();
        let n = u.len();
        let mut g = vec![0.0; n];
        let mut values = vec![0.0; assembler.nnz()];
        assembler.assemble(model, u, &mut g, None, Some(&mut values));
        let linear = self.linear.as_mut().expect("analysed at the first step");
        let factor = linear.factor(&values, assembler.diagonal(), false).ok_or(
            SensitivityRunError::Indefinite {
                step,
                shift: f64::INFINITY,
            },
        )?;
        if factor.shift != 0.0 {
            return Err(SensitivityRunError::Indefinite {
                step,
                shift: factor.shift,
            });
        }
        let free = assembler.free();
        let mut constrained = vec![true; n];
        free.global()
            .iter()
            .for_each(|&d| constrained[d as usize] = false);
        // each set's residual alone: for the energies' g_e · u̇_e
        let set_residuals: Vec<Vec<f64>> = model
            .groups()
            .iter()
            .map(|grp| {
                let mut gs = vec![0.0; n];
                grp.assemble(u, EvalPath::Fast, 0..grp.len(), &mut gs, None, None);
                gs
            })
            .collect();
        let mut out = Vec::with_capacity(self.tracked.len());
        for t in &mut self.tracked {
            let groups = model.groups();
            // b = ∂g/∂p + ∂g/∂h ḣ_n, and ∂W/∂p per set
            let mut b = vec![0.0; n];
            let mut w_direct = Vec::with_capacity(groups.len());
            for (k, grp) in groups.iter().enumerate() {
                let param = t.spec.param_for(grp.name());
                let h = &t.history[k];
                let moves = param.is_some() || !h.is_empty();
                let w = if moves {
                    grp.residual_sensitivity(u, param, h, &mut b)
                        .map_err(|source| element_error(&t.spec, grp.name(), source))?
                } else if !self.checked {
                    // nothing of this set moves yet; still, a set that
                    // does not opt in is refused now, not at its first use
                    let mut scratch = vec![0.0; n];
                    grp.residual_sensitivity(u, None, &[], &mut scratch)
                        .map_err(|source| element_error(&t.spec, grp.name(), source))?;
                    0.0
                } else {
                    0.0
                };
                w_direct.push(w);
            }
            // K u̇_f = −b_f
            let mut x = vec![0.0; free.len()];
            free.gather(&b, &mut x);
            x.iter_mut().for_each(|v| *v = -*v);
            factor.solve_in_place(&mut x);
            let mut u_dot = vec![0.0; n];
            free.scatter(&x, &mut u_dot);
            // ġ = K_full u̇ + b at the constrained DOFs (the reactions'
            // derivative; at the free ones K u̇ + b = 0 by construction)
            let mut g_dot = b;
            free.global().iter().for_each(|&d| g_dot[d as usize] = 0.0);
            for grp in groups {
                grp.tangent_times(u, &u_dot, &constrained, &mut g_dot);
            }
            let set_energy_dot = set_residuals
                .iter()
                .zip(&w_direct)
                .map(|(gs, w)| w + gs.iter().zip(&u_dot).map(|(a, b)| a * b).sum::<f64>())
                .collect();
            // ḣ_(n+1)
            let mut next = Vec::with_capacity(groups.len());
            for (k, grp) in groups.iter().enumerate() {
                let mut h = Vec::new();
                if grp.history_len() > 0 {
                    grp.history_sensitivity(
                        u,
                        &u_dot,
                        t.spec.param_for(grp.name()),
                        &t.history[k],
                        &mut h,
                    )
                    .map_err(|source| element_error(&t.spec, grp.name(), source))?;
                }
                next.push(h);
            }
            t.history = next;
            out.push(StepDerivatives {
                u_dot,
                g_dot,
                set_energy_dot,
            });
        }
        self.checked = true;
        Ok(Some(out))
    }
}

fn element_error(spec: &ParamSpec, set: &str, source: SensitivityError) -> SensitivityRunError {
    SensitivityRunError::Element {
        key: spec.key.clone(),
        set: set.to_string(),
        source,
    }
}

/// `Ok` if some set of `model` carries `spec`.
fn check_selects(spec: &ParamSpec, model: &Model) -> Result<(), SensitivityRunError> {
    if model
        .groups()
        .iter()
        .any(|g| spec.param_for(g.name()).is_some())
    {
        return Ok(());
    }
    let sets: Vec<String> = model
        .groups()
        .iter()
        .map(|g| format!("'{}'", g.name()))
        .collect();
    Err(SensitivityRunError::NoSet {
        key: spec.key.clone(),
        what: spec.sets.describe(),
        sets: sets.join(", "),
    })
}

impl ParamSpec {
    /// The parameter as the elements of set `set` read it, if the set
    /// carries it.
    pub fn param_for(&self, set: &str) -> Option<Param<'_>> {
        self.sets
            .selects(set)
            .then(|| Param::proportional(&self.name, self.value))
    }
}
