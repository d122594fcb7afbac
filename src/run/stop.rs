//! What ends a run after its current step (an interruption, the time
//! limit, an output that failed), checked through the user's hooks: after
//! every step, and within a step between Newton iterations and cut
//! sub-steps ([`Hooks::cancelled`]).

use super::RunOptions;
use crate::model::Model;
use crate::pipeline::{HookError, Hooks, SceneHooks};
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// What ends a run after its current step: an interruption, the time
/// limit, an output that could not be written.
pub(super) struct Stop {
    pub(super) options: RunOptions,
    /// Checkpoints: every how many steps, the scene's label, file and hash.
    pub(super) checkpoints: Option<(usize, String, String, String)>,
    started: Instant,
    pub(super) output_failed: AtomicBool,
    /// Why the run stopped, and after which step.
    pub(super) stopped: std::sync::Mutex<Option<(StopReason, usize)>>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum StopReason {
    Interrupted,
    TimeLimit(f64),
    OutputFailed,
    /// A step left the tissue without an element (its remodelling or an
    /// ablation removed them all): the run fails there.
    Emptied,
}

impl Stop {
    pub(super) fn new(options: &RunOptions) -> Self {
        Self {
            options: options.clone(),
            checkpoints: None,
            started: Instant::now(),
            output_failed: AtomicBool::new(false),
            stopped: std::sync::Mutex::new(None),
        }
    }

    /// Whether the run stops after `step`.
    fn check(&self, step: usize) -> ControlFlow<()> {
        let interrupted = self
            .options
            .interrupt
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed));
        let reason = if self.output_failed.load(Ordering::Relaxed) {
            Some(StopReason::OutputFailed)
        } else if interrupted {
            Some(StopReason::Interrupted)
        } else {
            self.options
                .time_limit
                .filter(|&t| self.started.elapsed().as_secs_f64() >= t)
                .map(StopReason::TimeLimit)
        };
        match reason {
            Some(r) => {
                if let Ok(mut s) = self.stopped.lock() {
                    *s = Some((r, step));
                }
                ControlFlow::Break(())
            }
            None => ControlFlow::Continue(()),
        }
    }

    pub(super) fn stopped(&self) -> Option<(StopReason, usize)> {
        self.stopped.lock().ok().and_then(|s| *s)
    }
}

/// The user's hooks, and the stop checked after every step.
pub(super) struct Guarded<'a> {
    pub(super) hooks: &'a mut dyn SceneHooks,
    pub(super) stop: &'a Stop,
    /// The scene key whose value drives the loading (`loading.stretch`,
    /// `force.total`, …) with its value: what an emptied tissue names.
    pub(super) load_key: String,
    /// The last step completed (0 before the first).
    pub(super) step: usize,
    /// The state the last completed step ended at (empty before the
    /// first): a remodelling that starts from it is that step's own, one
    /// from any other state an event inside the next step.
    pub(super) step_end: Vec<f64>,
    /// Where the remodelling under way started ([`Hooks::before_remodel`];
    /// `None` before the first).
    pub(super) remodelling: Option<Remodelling>,
}

/// What a run or a dry run of a scene whose tissue has no element to
/// start with says (`load_key`: [`Guarded::load_key`]).
pub(super) fn empty_at_start(load_key: &str) -> String {
    format!(
        "the scene's tissue has no element (at the start): nothing to simulate; check its geometry and {load_key}"
    )
}

/// Where a remodelling starts from, as [`Guarded`] tells it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Remodelling {
    /// The end of the last completed step (the remodel stage after it).
    StepEnd,
    /// A topology event inside the step after it (`tissue.remodel_events
    /// = "in-step"`).
    InStep,
}

impl Guarded<'_> {
    /// An error when `model`, a model the scene just built for its tissue
    /// (at the start, an ablation or a remodelling), holds no element: the
    /// runs after it would be steps of nothing (zero reaction, energy and
    /// iterations) under a `complete` manifest. The step it names is the
    /// one the emptying belongs to: the last completed one when its own
    /// remodelling emptied the tissue (its row, solved on the tissue
    /// before, is kept), the next one when an event inside it did (no row).
    fn not_empty(&self, model: &Model) -> Result<(), HookError> {
        if model.n_elements() > 0 {
            return Ok(());
        }
        let key = &self.load_key;
        let (step, what) = match self.remodelling {
            None if self.step == 0 => (0, empty_at_start(key)),
            Some(Remodelling::InStep) => {
                let step = self.step + 1;
                let what = format!(
                    "step {step} left the tissue without any element (its remodelling at a topology event inside the step removed every bar and cell): the loading is too large for the tissue — lower {key}, or give the tissue more cells"
                );
                (step, what)
            }
            _ => {
                let step = self.step;
                let what = format!(
                    "step {step} left the tissue without any element (its remodelling removed every bar and cell): the loading is too large for the tissue — lower {key}, or give the tissue more cells"
                );
                (step, what)
            }
        };
        if let Ok(mut s) = self.stop.stopped.lock() {
            *s = Some((StopReason::Emptied, step));
        }
        Err(what.into())
    }
}

macro_rules! guarded_hooks {
    ($body:ty) => {
        impl Hooks<$body> for Guarded<'_> {
            fn before_remodel(&mut self, tissue: &$body, state: &[f64]) {
                self.remodelling = Some(if state == self.step_end.as_slice() {
                    Remodelling::StepEnd
                } else {
                    Remodelling::InStep
                });
                Hooks::<$body>::before_remodel(self.hooks, tissue, state)
            }

            fn add_elements(
                &mut self,
                tissue: &$body,
                state: &[f64],
                model: &mut Model,
            ) -> Result<(), HookError> {
                // the scene's own sets only: the user's may be empty
                self.not_empty(model)?;
                Hooks::<$body>::add_elements(self.hooks, tissue, state, model)
            }

            fn cancelled(&mut self, step: usize) -> bool {
                // within step `step`: the run ends after the one before
                Hooks::<$body>::cancelled(self.hooks, step)
                    || self.stop.check(step.saturating_sub(1)).is_break()
            }

            fn after_step(
                &mut self,
                step: usize,
                tissue: &$body,
                system: &crate::system::System,
                state: &[f64],
            ) -> ControlFlow<()> {
                self.step = step;
                self.step_end.clear();
                self.step_end.extend_from_slice(state);
                Hooks::<$body>::after_step(self.hooks, step, tissue, system, state)?;
                self.stop.check(step)
            }
        }
    };
}

guarded_hooks!(crate::tissue::Tissue);
guarded_hooks!(crate::tissue::Tissue<3>);
guarded_hooks!(crate::aggregate::Aggregate);
