//! S1 of the source study: cell-centred extension of a 45-node rectangle
//! under a ramped end force, on a frozen or a Delaunay-updated topology.

use crate::dofs::Constraints;
use crate::model::{ElementSet, Model, SetHandle};
use crate::pipeline::{
    self, Hooks, Protocol, Remodel, Remodelling, SceneError, Simulation, Solved, StepObserver,
};
use crate::remodel::RestPolicy;
use crate::solver::NewtonOptions;
use crate::system::SetupError;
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
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// Numeric factorisations Newton attempted in the step
    /// ([`Solved::factorizations`](crate::pipeline::Solved::factorizations)).
    #[serde(default)]
    pub factorizations: usize,
}

/// The name of S1's load set.
pub const LOADS: &str = "end loads";

/// The extension scene as the pipeline runs it: the end loads and the rows.
pub struct ExtensionProtocol<'a> {
    scene: &'a Extension,
    left: Vec<usize>,
    right: Vec<usize>,
    x0: Vec<f64>,
    newton: NewtonOptions,
    loads: Option<SetHandle<NodalLoad>>,
    per_node: f64,
}

impl<'a> ExtensionProtocol<'a> {
    /// The protocol of `scene`.
    pub fn new(scene: &'a Extension) -> Self {
        Self {
            scene,
            left: Vec::new(),
            right: Vec::new(),
            x0: Vec::new(),
            newton: NewtonOptions::scenes(),
            loads: None,
            per_node: 0.0,
        }
    }
}

impl Protocol for ExtensionProtocol<'_> {
    type Record = ExtensionStep;
    type Body = Tissue;

    fn tissue(&mut self) -> Result<Tissue, SceneError> {
        let scene = self.scene;
        if scene.steps == 0 || scene.steps > super::MAX_STEPS {
            return Err(SceneError::Parameter {
                name: "steps",
                value: scene.steps as f64,
                why: "≥ 1, at most MAX_STEPS = 1e7",
            });
        }
        let spec = TissueSpec {
            nodal: Network::elastic(scene.k),
            vertex: Network::none(),
            ..TissueSpec::default()
        };
        let tissue = Tissue::new(
            rectangle_grid(scene.nx, scene.ny, scene.amplitude, scene.seed),
            spec,
        )?;
        (self.left, self.right) = (tissue.left_side(0.5), tissue.right_side(0.5));
        self.x0 = self.right.iter().map(|&i| tissue.nodes[i][0]).collect();
        Ok(tissue)
    }

    fn steps(&self) -> usize {
        self.scene.steps
    }

    fn newton(&self) -> &NewtonOptions {
        &self.newton
    }

    fn remodel(&self) -> Option<Remodel> {
        self.scene.remodel.then_some(Remodel {
            policy: RestPolicy::Refresh,
            map: None,
            scope: Default::default(),
        })
    }

    fn constraints(&self, tissue: &Tissue) -> Constraints {
        let mut c = tissue.no_constraints();
        self.left.iter().for_each(|&i| c.fix_node(i));
        c
    }

    /// The end loads, at the current force per node.
    fn add_elements(
        &mut self,
        tissue: &Tissue,
        _state: &[f64],
        model: &mut Model,
    ) -> Result<(), SceneError> {
        let mut loads = ElementSet::on(LOADS, &tissue.dofs);
        for &i in &self.right {
            loads
                .push_nodes(
                    NodalLoad::new([self.per_node, 0.0]),
                    &tissue.dofs,
                    &[i],
                    &[],
                )
                .map_err(SetupError::from)?;
        }
        self.loads = Some(model.add(loads).map_err(SetupError::from)?);
        Ok(())
    }

    fn load(&mut self, step: usize, _at: f64, sim: &mut Simulation) {
        let force = self.scene.force * step as f64 / self.scene.steps as f64;
        self.per_node = force / self.right.len() as f64;
        if let Some(loads) = self.loads.and_then(|h| sim.system.elements_mut(h)) {
            loads
                .iter_mut()
                .for_each(|l| l.force = [self.per_node, 0.0].into());
        }
    }

    /// The force per loaded node (the loads of a rebuilt model).
    fn save(&self) -> Vec<f64> {
        vec![self.per_node]
    }

    fn restore(&mut self, saved: &[f64]) -> Result<(), SceneError> {
        match saved {
            &[per_node] => {
                self.per_node = per_node;
                Ok(())
            }
            _ => Err(SceneError::Checkpoint(format!(
                "an extension protocol saves 1 number, the checkpoint has {}",
                saved.len()
            ))),
        }
    }

    fn record(&mut self, step: usize, sim: &Simulation, solved: &Solved) -> ExtensionStep {
        let displacement = self
            .right
            .iter()
            .zip(&self.x0)
            .map(|(&i, &x)| sim.state[sim.tissue.dofs.node(i, 0)] - x)
            .sum::<f64>()
            / self.right.len() as f64;
        ExtensionStep {
            step,
            force: self.scene.force * step as f64 / self.scene.steps as f64,
            displacement,
            events: 0,
            iterations: solved.iterations,
            factorizations: solved.factorizations,
        }
    }

    fn remodelled(&self, record: &mut ExtensionStep, r: &Remodelling) {
        record.events = r.nodal_events;
    }
}

/// Runs S1.
pub fn run_extension(scene: &Extension) -> Result<Vec<ExtensionStep>, SceneError> {
    run_extension_with(scene, &mut |_, _, _, _| {})
}

/// Runs S1; `observe` sees every step.
pub fn run_extension_with(
    scene: &Extension,
    observe: &mut super::OnStep<'_, ExtensionStep>,
) -> Result<Vec<ExtensionStep>, SceneError> {
    run_extension_with_hooks(scene, &mut (), observe)
}

/// Runs S1 with the user's `hooks` (see [`crate::pipeline::Hooks`]).
pub fn run_extension_with_hooks<H: Hooks + ?Sized, O: StepObserver<ExtensionStep> + ?Sized>(
    scene: &Extension,
    hooks: &mut H,
    observe: &mut O,
) -> Result<Vec<ExtensionStep>, SceneError> {
    pipeline::run(&mut ExtensionProtocol::new(scene), hooks, observe).map(|r| r.steps)
}

impl super::kind::SceneKind for Extension {
    fn table(&self) -> &'static str {
        "force"
    }

    /// An extension checks its parameters as it builds (nothing before).
    fn validate(&self) -> Result<(), SceneError> {
        Ok(())
    }

    fn steps(&self) -> usize {
        self.steps
    }

    fn describe(&self) -> String {
        format!("end force ramped to {}", self.force)
    }

    fn remodels(&self) -> bool {
        self.remodel
    }

    fn nodes(&self) -> usize {
        self.nx
            .saturating_add(1)
            .saturating_mul(self.ny.saturating_add(1))
    }

    fn prepare(&self) -> Result<super::kind::Prepared, SceneError> {
        super::kind::prepared(ExtensionProtocol::new(self), |t| t.nodes.len())
    }

    fn run_with_hooks(&self, hooks: &mut dyn pipeline::SceneHooks) -> Result<(), SceneError> {
        run_extension_with_hooks(self, hooks, &mut ()).map(|_| ())
    }

    fn write_template(&self, w: &mut dyn super::kind::TemplateWriter) -> Result<(), String> {
        w.table("geometry");
        w.int("grid", self.nx);
        w.int("grid_y", self.ny);
        w.float("amplitude", self.amplitude);
        w.int("seed", self.seed as usize);
        w.cell_centred(self.k);
        w.table("force");
        w.float("total", self.force);
        w.int("steps", self.steps);
        if self.remodel {
            w.table("remodel");
            w.string("policy", "refresh");
            w.string("map", "none");
        }
        Ok(())
    }

    fn load_key(&self) -> String {
        format!("force.total (= {:?})", self.force)
    }

    fn run_in(&self, folder: &mut dyn super::RunFolder) {
        folder.extension(self)
    }
}
