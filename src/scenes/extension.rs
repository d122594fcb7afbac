//! S1 of the source study: cell-centred extension of a 45-node rectangle
//! under a ramped end force, on a frozen or a Delaunay-updated topology.

use super::stretch::SceneError;
use crate::model::{ElementSet, Model};
use crate::remodel::{RestPolicy, remesh};
use crate::solver::NewtonOptions;
use crate::system::System;
use crate::tissue::points::rectangle_grid;
use crate::tissue::{Network, Tissue, TissueSpec};
use monolayer_elements::NodalLoad;

/// The S1 set-up: a grid of `nx × ny` unit squares (8 × 4: 45 nodes),
/// elastic nodal bars only, the left side clamped, a total force `force`
/// on the right side ramped over `steps` steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Extension {
    /// Squares along x.
    pub nx: usize,
    /// Squares along y.
    pub ny: usize,
    /// Node perturbation.
    pub amplitude: f64,
    /// Seed.
    pub seed: u64,
    /// Nodal-bar stiffness.
    pub k: f64,
    /// Total end force at the last step.
    pub force: f64,
    /// Load steps.
    pub steps: usize,
    /// Re-triangulate after every step, new bars stress-free.
    pub remodel: bool,
}

impl Extension {
    /// S1 with the source's 45 nodes; the total force 2 (about 35 %
    /// extension of the frozen network) is our choice — the source gives
    /// none.
    pub fn s1(remodel: bool) -> Self {
        Extension {
            nx: 8,
            ny: 4,
            amplitude: 0.1,
            seed: 3,
            k: 1.0,
            force: 2.0,
            steps: 80,
            remodel,
        }
    }
}

/// One load step of S1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtensionStep {
    /// Step, 1-based.
    pub step: usize,
    /// Total applied force.
    pub force: f64,
    /// Mean `x` displacement of the loaded side.
    pub displacement: f64,
    /// Nodal bars born + died after the step.
    pub events: usize,
    /// Newton iterations of the step.
    pub iterations: usize,
}

const LOADS: &str = "end loads";

fn with_loads(mut model: Model, right: &[usize], per_node: f64) -> Result<Model, SceneError> {
    let mut loads = ElementSet::new(LOADS);
    for &i in right {
        loads
            .push(NodalLoad::new([per_node, 0.0]), &[2 * i, 2 * i + 1])
            .map_err(crate::system::SetupError::from)?;
    }
    model.add(loads).map_err(crate::system::SetupError::from)?;
    Ok(model)
}

/// Runs S1.
pub fn run_extension(scene: &Extension) -> Result<Vec<ExtensionStep>, SceneError> {
    run_extension_with(scene, &mut |_, _, _, _| {})
}

/// Runs S1; `observe` sees every converged step before any remodelling
/// (its `events` are filled in afterwards, in the returned steps).
pub fn run_extension_with(
    scene: &Extension,
    observe: &mut super::StepObserver<'_, ExtensionStep>,
) -> Result<Vec<ExtensionStep>, SceneError> {
    let spec = TissueSpec {
        nodal: Network::elastic(scene.k),
        vertex: Network::none(),
        ..TissueSpec::default()
    };
    let mut tissue = Tissue::new(
        rectangle_grid(scene.nx, scene.ny, scene.amplitude, scene.seed),
        spec,
    )?;
    let (left, right) = (tissue.left_side(0.5), tissue.right_side(0.5));
    let constraints = |t: &Tissue| {
        let mut c = t.no_constraints();
        left.iter().for_each(|&i| c.fix_node(i));
        c
    };
    let x0: Vec<f64> = right.iter().map(|&i| tissue.nodes[i][0]).collect();
    let mut u = tissue.initial_state();
    let mut system = System::new(
        with_loads(tissue.build_model()?, &right, 0.0)?,
        constraints(&tissue),
    )?;
    let newton = NewtonOptions::default();
    let mut out = Vec::with_capacity(scene.steps.min(1 << 16));
    for step in 1..=scene.steps {
        let force = scene.force * step as f64 / scene.steps as f64;
        let per_node = force / right.len() as f64;
        if let Some(set) = system.model.set_mut::<NodalLoad>(LOADS) {
            set.elements_mut()
                .iter_mut()
                .for_each(|l| l.force = [per_node, 0.0]);
        }
        let report = system
            .solve(&mut u, &newton, &mut ())
            .map_err(|source| SceneError::Solve { step, source })?;
        system.model.commit(&u);
        let displacement = right
            .iter()
            .zip(&x0)
            .map(|(&i, &x)| u[2 * i] - x)
            .sum::<f64>()
            / right.len() as f64;
        let mut record = ExtensionStep {
            step,
            force,
            displacement,
            events: 0,
            iterations: report.iterations,
        };
        observe(&tissue, &system.model, &u, &record);
        if scene.remodel
            && let Some(r) = remesh(&tissue, &system.model, &u, RestPolicy::Refresh)?
        {
            record.events = r.nodal_events;
            system = System::rebuilt(
                with_loads(r.model, &right, per_node)?,
                constraints(&r.tissue),
                &system,
            )?;
            (tissue, u) = (r.tissue, r.state);
        }
        out.push(record);
    }
    Ok(out)
}
