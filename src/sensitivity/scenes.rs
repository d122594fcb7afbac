//! The built-in scenes' columns and their derivatives: what a sensitivity
//! run of a stretch (S5, S8) or a wound (S7) reports.
//!
//! * `reaction` (stretch): `R_x = Σ_(i on the right grip) g_x^i`, linear in
//!   the residual: its derivative is the same sum of `dg/dp`.
//! * `energy_nodal`, `energy_vertex`, `energy_area`, `energy_xi`, and
//!   `energy_<set>` of a user's set: `Σ_e g_e · u̇_e + ∂W_e/∂p` over the
//!   sets of the role.
//! * `wound_area` (wound): the ablated cells' area, a polynomial (of degree
//!   at most 4 with ξ-relaxed vertices) in the state: its derivative along
//!   `u̇` is the five-point central difference, exact for such a
//!   polynomial up to round-off (step 1/‖u̇‖_∞ · 10⁻²).

use super::observer::{ColumnDerivatives, SensitivityObserver, SensitivityTable};
use super::{ParamSpec, SensitivityRunError, StepDerivatives, Tracker};
use crate::model::SetHandle;
use crate::pipeline::{self, Hooks, SceneError};
use crate::scenes::Scene;
use crate::scenes::stretch::{Stretch, StretchProtocol, grips, run_stretch_with_hooks};
use crate::system::System;
use crate::tissue::Tissue;

/// A sensitivity run that failed.
#[derive(Debug, thiserror::Error)]
pub enum SensitivityFailure {
    /// The keys.
    #[error("{0}")]
    Key(String),
    /// The scene cannot be differentiated (its kind, its set-up).
    #[error("{0}")]
    Unsupported(String),
    /// The run failed.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A step's sensitivities failed.
    #[error(transparent)]
    Step(#[from] SensitivityRunError),
}

/// The sensitivities of `scene`'s run in the parameters `keys`
/// (comma-separated; see [`super::parse_keys`]) with the user's `hooks`:
/// every step's columns and their derivatives. Stretch scenes in the plane
/// (S5, S8); a remodelled run's derivatives stop at its first topology
/// change ([`SensitivityTable::stopped`]).
pub fn sensitivities<H: Hooks + ?Sized>(
    scene: &Scene,
    keys: &str,
    hooks: &mut H,
) -> Result<SensitivityTable, SensitivityFailure> {
    match scene {
        Scene::Stretch(s) if s.surface.is_plane() => {
            let params = super::parse_keys(keys, Some(&s.spec)).map_err(SensitivityFailure::Key)?;
            stretch(s, params, hooks)
        }
        Scene::Stretch(_) => Err(SensitivityFailure::Unsupported(
            "sensitivities of a stretch on a surface are not implemented: run it in the plane \
             (geometry.surface = \"plane\")"
                .into(),
        )),
        other => Err(SensitivityFailure::Unsupported(format!(
            "sensitivities are implemented for the stretch scenes in the plane (S5, S8); this \
             scene is a {} (docs/SENSITIVITY.md)",
            match other {
                Scene::Wound(_) => "wound scene",
                Scene::Extension(_) => "extension scene",
                Scene::Aggregate(_) => "3D aggregate",
                _ => "scene kind of its own",
            }
        ))),
    }
}

/// The wall time (s) of `scene`'s plain run — the same pipeline, no
/// sensitivities, no outputs: what [`sensitivities`]' cost compares to.
pub fn plain_run_seconds(scene: &Scene) -> Result<f64, SensitivityFailure> {
    let started = std::time::Instant::now();
    match scene {
        Scene::Stretch(s) if s.surface.is_plane() => {
            run_stretch_with_hooks(s, &mut (), &mut ())?;
        }
        _ => {
            return Err(SensitivityFailure::Unsupported(
                "a plain run is timed for the scenes sensitivities support only".into(),
            ));
        }
    }
    Ok(started.elapsed().as_secs_f64())
}

fn stretch<H: Hooks + ?Sized>(
    scene: &Stretch,
    params: Vec<ParamSpec>,
    hooks: &mut H,
) -> Result<SensitivityTable, SensitivityFailure> {
    let columns = StretchColumns {
        scene,
        right: None,
        names: None,
    };
    // the model the run starts with: a first step remodelled inside is
    // recognised by its model
    let start = pipeline::prepare(&mut StretchProtocol::<2>::new(scene), hooks)?;
    let tracker = Tracker::new(params).starting_with(start.system.model());
    drop(start);
    let mut observer = SensitivityObserver::new(tracker, columns);
    run_stretch_with_hooks(scene, hooks, &mut observer)?;
    Ok(observer.finish::<Tissue>()?)
}

/// A stretch's columns: the reaction on the right grip and the energies.
struct StretchColumns<'a> {
    scene: &'a Stretch,
    /// The right grip's nodes (of the initial tissue).
    right: Option<Vec<usize>>,
    /// The columns, fixed at the first step (the user's sets by name).
    names: Option<Vec<String>>,
}

/// The energy roles of a tissue's model: for each set, its column.
fn energy_columns(tissue: &Tissue, system: &System) -> Vec<(usize, String)> {
    let s = &tissue.sets;
    let model = system.model();
    let role = |k: usize| -> String {
        if s.nodal.iter().any(|h| h.index() == k) {
            "energy_nodal".into()
        } else if s.vertex.iter().any(|h| h.index() == k) {
            "energy_vertex".into()
        } else if s.area.map(|h: SetHandle<_>| h.index()) == Some(k) {
            "energy_area".into()
        } else if s.xi.map(|h: SetHandle<_>| h.index()) == Some(k) {
            "energy_xi".into()
        } else {
            format!("energy_{}", model.groups()[k].name().replace(' ', "_"))
        }
    };
    (0..model.groups().len()).map(|k| (k, role(k))).collect()
}

impl StretchColumns<'_> {
    fn prepare(&mut self, tissue: &Tissue, system: &System) {
        if self.right.is_none() {
            self.right = Some(grips(self.scene, tissue).2);
        }
        if self.names.is_none() {
            let mut names = vec!["reaction".to_string()];
            for (_, c) in energy_columns(tissue, system) {
                if !names.contains(&c) {
                    names.push(c);
                }
            }
            self.names = Some(names);
        }
    }

    /// The reaction and the energies from a residual-like vector `g` and
    /// per-set energies `w`.
    fn assemble(&self, tissue: &Tissue, system: &System, g: &[f64], w: &[f64]) -> Vec<f64> {
        let names = self.names.as_deref().unwrap_or_default();
        let mut out = vec![0.0; names.len()];
        let right = self.right.as_deref().unwrap_or_default();
        out[0] = tissue.reaction_x(g, right);
        for (k, c) in energy_columns(tissue, system) {
            if let Some(i) = names.iter().position(|n| *n == c) {
                out[i] += w[k];
            }
        }
        out
    }
}

impl ColumnDerivatives<Tissue> for StretchColumns<'_> {
    fn columns(&self) -> Vec<String> {
        self.names.clone().unwrap_or_default()
    }

    fn values(&mut self, tissue: &Tissue, system: &System, u: &[f64]) -> Vec<f64> {
        self.prepare(tissue, system);
        let w: Vec<f64> = system
            .model()
            .energies(u)
            .into_iter()
            .map(|e| e.1)
            .collect();
        self.assemble(tissue, system, &system.residual(u), &w)
    }

    fn derivatives(
        &mut self,
        tissue: &Tissue,
        system: &System,
        _u: &[f64],
        d: &StepDerivatives,
    ) -> Vec<f64> {
        self.prepare(tissue, system);
        self.assemble(tissue, system, &d.g_dot, &d.set_energy_dot)
    }
}
