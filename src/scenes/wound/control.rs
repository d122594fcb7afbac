//! A wound run steered from outside, step by step (issue 40, item 4: a
//! per-step Python callback that sees the state and changes the scene's
//! parameters).
//!
//! The pipeline's user hooks see every converged step
//! ([`Hooks::after_step`](crate::pipeline::Hooks::after_step)) but cannot
//! change the simulation: no hook has it mutably. So the hook that sees
//! the step hands its changes to a [`WoundControl`] shared with the scene,
//! and the wound protocol applies them at the start of the next step
//! ([`Protocol::begin`](crate::pipeline::Protocol::begin)), where it
//! applies its own events. The protocol also leaves each step's row there
//! for the hook to read.

use super::{Simulation, TissueLaw, WoundProtocol, WoundStep};
use crate::pipeline::SceneError;
use std::sync::{Arc, Mutex, PoisonError};

/// Changes of a wound scene's parameters, from the next step on.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Changes {
    /// The ring factor on the wound-ring bars' `ε_c` (`wound.ring_factor`):
    /// it replaces the schedule from then on.
    pub ring_factor: Option<f64>,
    /// New stiffnesses `k` of nodal branches (`tissue.nodal[i].k`): `(i,
    /// k)`; every bar of the branch, wounded ones too, scaled by the ratio.
    pub nodal_k: Vec<(usize, f64)>,
    /// The same for vertex branches (`tissue.vertex[i].k`).
    pub vertex_k: Vec<(usize, f64)>,
}

impl Changes {
    /// Whether there is nothing to change.
    pub fn is_empty(&self) -> bool {
        self.ring_factor.is_none() && self.nodal_k.is_empty() && self.vertex_k.is_empty()
    }

    /// `later` on top of these changes (a later value of a key wins).
    fn merge(&mut self, later: Changes) {
        self.ring_factor = later.ring_factor.or(self.ring_factor);
        self.nodal_k.extend(later.nodal_k);
        self.vertex_k.extend(later.vertex_k);
    }
}

#[derive(Default)]
struct Shared {
    /// The row of the last recorded step (before its remodelling events).
    row: Option<WoundStep>,
    /// What the next step applies.
    pending: Changes,
}

/// What a wound run shares with whoever steers it: the last row, and the
/// changes for the next step. Clones share it. Two controls are equal when
/// they are the same one; a scene's `Debug` text shows only that it has one.
#[derive(Clone, Default)]
pub struct WoundControl(Arc<Mutex<Shared>>);

impl WoundControl {
    /// A new control, nothing pending.
    pub fn new() -> Self {
        Self::default()
    }

    fn with<T>(&self, f: impl FnOnce(&mut Shared) -> T) -> T {
        f(&mut self.0.lock().unwrap_or_else(PoisonError::into_inner))
    }

    /// The row of the last step recorded (its remodelling events not yet
    /// counted): `None` before the first.
    pub fn row(&self) -> Option<WoundStep> {
        self.with(|s| s.row.clone())
    }

    /// Asks for `changes` from the next step on.
    pub fn change(&self, changes: Changes) {
        self.with(|s| s.pending.merge(changes));
    }

    pub(super) fn publish(&self, row: &WoundStep) {
        self.with(|s| s.row = Some(row.clone()));
    }

    pub(super) fn take(&self) -> Changes {
        self.with(|s| std::mem::take(&mut s.pending))
    }
}

impl PartialEq for WoundControl {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl std::fmt::Debug for WoundControl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("WoundControl")
    }
}

impl WoundProtocol<'_> {
    /// Applies a steering's `changes` at the start of a step: the ring
    /// factor kept for [`WoundProtocol::ring_factor`]; a branch's new `k`
    /// in the spec (new bars of a remodelling) and, as the ratio to the
    /// old, on every bar of the branch (the wound's weakened ones keep
    /// their factor).
    pub(super) fn steer(
        &mut self,
        changes: Changes,
        sim: &mut Simulation,
    ) -> Result<(), SceneError> {
        let invalid = |key, why: String| Err(SceneError::Invalid { key, why });
        if let Some(f) = changes.ring_factor {
            if !(f.is_finite() && f > 0.0) {
                return invalid(
                    "wound.ring_factor",
                    format!("{f}: give a finite factor > 0"),
                );
            }
            self.steered_ring = Some(f);
        }
        let t = &mut sim.tissue;
        for (key, network, changes) in [
            ("tissue.nodal", &mut t.spec.nodal, &changes.nodal_k),
            ("tissue.vertex", &mut t.spec.vertex, &changes.vertex_k),
        ] {
            for &(i, k) in changes {
                let n = network.branches.len();
                let Some(branch) = network.branches.get_mut(i) else {
                    return invalid(key, format!("branch {i} of {n}: the network has {n}"));
                };
                if !(k.is_finite() && k > 0.0 && branch.k > 0.0) {
                    let why = format!(
                        "[{i}].k {} → {k}: give a finite k > 0 (of a branch with k > 0)",
                        branch.k
                    );
                    return invalid(key, why);
                }
                let factor = k / branch.k;
                *branch = branch.stiffer(factor);
                branch.k = k;
                let scale = |law: &mut TissueLaw| law.scale_stiffness(factor);
                if key == "tissue.nodal" {
                    if let Some(&h) = t.sets.nodal.get(i)
                        && let Some(bars) = sim.system.elements_mut(h)
                    {
                        bars.iter_mut().for_each(|b| scale(&mut b.law));
                    }
                } else if let Some(&h) = t.sets.vertex.get(i)
                    && let Some(bars) = sim.system.elements_mut(h)
                {
                    bars.iter_mut().for_each(|b| scale(&mut b.law));
                }
            }
        }
        Ok(())
    }
}
