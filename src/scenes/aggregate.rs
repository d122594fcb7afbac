//! S2 of the source study: a 3D cell aggregate — a perturbed 5 × 5 × 9
//! lattice of cell centres, its filtered Delaunay tetrahedralisation as
//! elastic nodal bars — with one end face clamped and a force ramped on
//! the opposite face, on a frozen or a Delaunay-updated topology (the 3D
//! counterpart of S1, [`super::extension`]).

use crate::aggregate::{Aggregate, AggregateSpec, SliverQuality, perturbed_lattice};
use crate::dofs::Constraints;
use crate::model::{ElementSet, Model, SetHandle};
use crate::pipeline::{
    self, Hooks, Protocol, Remodelling, SceneError, Simulation, Solved, StepObserver,
};
use crate::remodel::RestPolicy;
use crate::solver::NewtonOptions;
use crate::system::SetupError;
use crate::tissue::Network;
use crate::topology::tetra::DEFAULT_TOL_Q;
use monolayer_elements::NodalLoad3;

/// The S2 set-up.
#[derive(Clone, Debug, PartialEq)]
pub struct AggregateExtension {
    /// Lattice points along `x` (the loaded axis), `y` and `z`.
    pub lattice: [usize; 3],
    /// Node perturbation (fraction of the spacing).
    pub amplitude: f64,
    /// Seed of the perturbation.
    pub seed: u64,
    /// Nodal-bar stiffness.
    pub k: f64,
    /// Total force on the end face at the last step (along `x`).
    pub force: f64,
    /// Load steps.
    pub steps: usize,
    /// Re-tetrahedralise after every step, new bars by this policy;
    /// `None`: a frozen topology.
    pub remodel: Option<RestPolicy>,
    /// The hull filter's tolerance on `q = 3r/R`.
    pub tol_q: f64,
    /// Where a remesh measures a new tetrahedron's quality for the sliver
    /// rule ([`AggregateSpec::sliver`]).
    pub sliver: SliverQuality,
}

impl AggregateExtension {
    /// S2 with the source's 225 nodes (9 along the loaded axis, 5 × 5
    /// across) and 80 load steps; the total force 8 (the end stress of S1,
    /// whose force 2 acts on a side of 4 spacings, on a face of 4 × 4) is
    /// our choice — the source gives none.
    pub fn s2(remodel: bool) -> Self {
        Self {
            lattice: [9, 5, 5],
            amplitude: 0.1,
            seed: 3,
            k: 1.0,
            force: 4.0,
            steps: 80,
            remodel: remodel.then_some(RestPolicy::Refresh),
            tol_q: DEFAULT_TOL_Q,
            sliver: SliverQuality::default(),
        }
    }

    /// The same scene on a frozen topology: the reference of the source's
    /// Fig. 4.2 for a remodelled one.
    pub fn frozen(&self) -> Self {
        Self {
            remodel: None,
            ..self.clone()
        }
    }

    /// Checks the parameters the aggregate does not.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |name, value: f64, why| Err(SceneError::Parameter { name, value, why });
        let nodes = self
            .lattice
            .iter()
            .try_fold(1usize, |a, &n| a.checked_mul(n));
        if self.lattice.iter().any(|&n| n < 2) || nodes.is_none_or(|n| n > 1 << 22) {
            let largest = self.lattice.iter().copied().max().unwrap_or(0);
            return bad(
                "lattice",
                largest as f64,
                "≥ 2 points per axis, at most 2^22 nodes",
            );
        }
        if !(self.amplitude.is_finite() && (0.0..0.5).contains(&self.amplitude)) {
            return bad("amplitude", self.amplitude, "finite, in [0, 0.5)");
        }
        if !(self.k.is_finite() && self.k > 0.0) {
            return bad("k", self.k, "finite and > 0");
        }
        if !self.force.is_finite() {
            return bad("force", self.force, "finite");
        }
        if self.steps == 0 || self.steps > super::MAX_STEPS {
            return bad("steps", self.steps as f64, "≥ 1, at most MAX_STEPS = 1e7");
        }
        Ok(())
    }
}

/// One load step of S2.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AggregateStep {
    /// Step, 1-based.
    pub step: usize,
    /// Total applied force.
    pub force: f64,
    /// Mean `x` displacement of the loaded face.
    pub displacement: f64,
    /// Reaction `R_x` on the clamped face (balances the force).
    pub reaction: f64,
    /// Bars born + died after the step.
    pub events: usize,
    /// Bars after the step.
    pub bars: usize,
    /// Tetrahedra of the complex the step was solved on that the hull
    /// filter kept to attach a node its quality rule would have cut off
    /// (each such node's best-shaped Delaunay tetrahedron:
    /// [`Tetrahedra::attaching_count`](crate::topology::tetra::Tetrahedra::attaching_count)).
    #[serde(default)]
    pub attaching: usize,
    /// Newton iterations of the step.
    pub iterations: usize,
    /// Numeric factorisations Newton attempted in the step
    /// ([`Solved::factorizations`](crate::pipeline::Solved::factorizations)).
    #[serde(default)]
    pub factorizations: usize,
}

/// The name of S2's load set.
pub const LOADS: &str = "end loads";

/// S2 as the pipeline runs it.
pub struct AggregateProtocol<'a> {
    scene: &'a AggregateExtension,
    clamped: Vec<usize>,
    loaded: Vec<usize>,
    x0: Vec<f64>,
    newton: NewtonOptions,
    loads: Option<SetHandle<NodalLoad3>>,
    per_node: f64,
}

impl<'a> AggregateProtocol<'a> {
    /// The protocol of `scene`.
    pub fn new(scene: &'a AggregateExtension) -> Self {
        Self {
            scene,
            clamped: Vec::new(),
            loaded: Vec::new(),
            x0: Vec::new(),
            newton: NewtonOptions::scenes(),
            loads: None,
            per_node: 0.0,
        }
    }

    fn force(&self, step: usize) -> f64 {
        self.scene.force * step as f64 / self.scene.steps as f64
    }
}

impl Protocol for AggregateProtocol<'_> {
    type Record = AggregateStep;
    type Body = Aggregate;

    fn tissue(&mut self) -> Result<Aggregate, SceneError> {
        let scene = self.scene;
        scene.validate()?;
        let [nx, ny, nz] = scene.lattice;
        let spec = AggregateSpec {
            nodal: Network::elastic(scene.k),
            tol_q: scene.tol_q,
            sliver: scene.sliver,
            ..AggregateSpec::default()
        };
        let body = Aggregate::new(
            perturbed_lattice(nx, ny, nz, scene.amplitude, scene.seed),
            spec,
        )?;
        (self.clamped, self.loaded) = (body.face(0, true, 0.5), body.face(0, false, 0.5));
        self.x0 = self.loaded.iter().map(|&i| body.nodes[i][0]).collect();
        Ok(body)
    }

    fn steps(&self) -> usize {
        self.scene.steps
    }

    fn newton(&self) -> &NewtonOptions {
        &self.newton
    }

    fn remodel(&self) -> Option<RestPolicy> {
        self.scene.remodel
    }

    fn constraints(&self, body: &Aggregate) -> Constraints {
        let mut c = Constraints::new(&body.dofs);
        self.clamped.iter().for_each(|&i| c.fix_node(i));
        c
    }

    /// The end loads, at the current force per node.
    fn add_elements(
        &mut self,
        body: &Aggregate,
        _state: &[f64],
        model: &mut Model,
    ) -> Result<(), SceneError> {
        let mut loads = ElementSet::on(LOADS, &body.dofs);
        for &i in &self.loaded {
            loads
                .push_nodes(
                    NodalLoad3::new([self.per_node, 0.0, 0.0]),
                    &body.dofs,
                    &[i],
                    &[],
                )
                .map_err(SetupError::from)?;
        }
        self.loads = Some(model.add(loads).map_err(SetupError::from)?);
        Ok(())
    }

    fn load(&mut self, step: usize, _at: f64, sim: &mut Simulation<Aggregate>) {
        self.per_node = self.force(step) / self.loaded.len() as f64;
        if let Some(loads) = self.loads.and_then(|h| sim.system.elements_mut(h)) {
            loads
                .iter_mut()
                .for_each(|l| l.force = [self.per_node, 0.0, 0.0].into());
        }
    }

    fn record(
        &mut self,
        step: usize,
        sim: &Simulation<Aggregate>,
        solved: &Solved,
    ) -> AggregateStep {
        let dofs = &sim.tissue.dofs;
        let displacement = self
            .loaded
            .iter()
            .zip(&self.x0)
            .map(|(&i, &x)| sim.state[dofs.node(i, 0)] - x)
            .sum::<f64>()
            / self.loaded.len() as f64;
        let reactions = sim.system.reactions(&sim.state);
        AggregateStep {
            step,
            force: self.force(step),
            displacement,
            reaction: reactions.sum(&self.clamped, 0),
            events: 0,
            bars: sim.tissue.tetrahedra.edges().len(),
            attaching: sim.tissue.tetrahedra.attaching_count(),
            iterations: solved.iterations,
            factorizations: solved.factorizations,
        }
    }

    fn remodelled(&self, record: &mut AggregateStep, r: &Remodelling) {
        record.events = r.nodal_events;
    }
}

/// The final displacement of a remodelled run over that of the frozen run
/// of the same ramp (curves of `(force, displacement)` points, as the
/// source's Fig. 4.2 compares them): `None` when either is empty, their
/// final forces differ (a run stopped early) or the frozen displacement
/// is 0.
pub fn final_ratio(dynamic: &[(f64, f64)], frozen: &[(f64, f64)]) -> Option<f64> {
    let (&(fd, d), &(ff, f)) = (dynamic.last()?, frozen.last()?);
    (fd == ff && f != 0.0)
        .then(|| d / f)
        .filter(|r| r.is_finite())
}

/// A finished S2 run.
pub type AggregateRun = pipeline::Run<AggregateStep, Aggregate>;

/// Runs S2.
pub fn run_aggregate(scene: &AggregateExtension) -> Result<AggregateRun, SceneError> {
    run_aggregate_with_hooks(scene, &mut (), &mut ())
}

/// Runs S2 with the user's `hooks`; `observe` sees every step.
pub fn run_aggregate_with_hooks<
    H: Hooks<Aggregate> + ?Sized,
    O: StepObserver<AggregateStep, Aggregate> + ?Sized,
>(
    scene: &AggregateExtension,
    hooks: &mut H,
    observe: &mut O,
) -> Result<AggregateRun, SceneError> {
    pipeline::run(&mut AggregateProtocol::new(scene), hooks, observe)
}

/// What a 3D aggregate cannot do yet.
pub const NO_CHECKPOINTS: &str =
    "checkpoints of a 3D aggregate are not supported yet (its tetrahedralisation is not saved)";

impl super::kind::SceneKind for AggregateExtension {
    fn table(&self) -> &'static str {
        "force"
    }

    fn validate(&self) -> Result<(), SceneError> {
        AggregateExtension::validate(self)
    }

    fn steps(&self) -> usize {
        self.steps
    }

    fn describe(&self) -> String {
        format!("3D aggregate, end force ramped to {}", self.force)
    }

    fn remodels(&self) -> bool {
        self.remodel.is_some()
    }

    fn nodes(&self) -> usize {
        self.lattice
            .iter()
            .fold(1usize, |n, &k| n.saturating_mul(k))
    }

    fn bytes_per_node(&self) -> f64 {
        super::kind::BYTES_PER_AGGREGATE_NODE
    }

    fn prepare(&self) -> Result<super::kind::Prepared, SceneError> {
        super::kind::prepared(AggregateProtocol::new(self), |a| a.nodes.len())
    }

    fn run_with_hooks(&self, hooks: &mut dyn pipeline::SceneHooks) -> Result<(), SceneError> {
        run_aggregate_with_hooks(self, hooks, &mut ()).map(|_| ())
    }

    fn write_template(&self, w: &mut dyn super::kind::TemplateWriter) -> Result<(), String> {
        if self.tol_q != DEFAULT_TOL_Q {
            return Err(format!(
                "a tetrahedron quality tolerance {} (a file has {DEFAULT_TOL_Q})",
                self.tol_q
            ));
        }
        if self.sliver != SliverQuality::default() {
            return Err(format!(
                "the sliver rule measured {:?} (a file has {:?})",
                self.sliver,
                SliverQuality::default()
            ));
        }
        let [nx, ny, nz] = self.lattice.map(|n| n.saturating_sub(1));
        w.table("geometry");
        w.int("grid", nx);
        w.int("grid_y", ny);
        w.int("grid_z", nz);
        w.float("amplitude", self.amplitude);
        w.int("seed", self.seed as usize);
        w.cell_centred(self.k);
        w.table("force");
        w.float("total", self.force);
        w.int("steps", self.steps);
        if let Some(policy) = self.remodel {
            w.table("remodel");
            w.rest_policy(&policy);
            w.string("map", "none");
        }
        Ok(())
    }

    fn no_checkpoints(&self) -> Option<&'static str> {
        Some(NO_CHECKPOINTS)
    }

    fn load_key(&self) -> String {
        format!("force.total (= {:?})", self.force)
    }

    fn run_in(&self, folder: &mut dyn super::RunFolder) {
        folder.aggregate(self)
    }
}
