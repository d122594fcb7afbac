//! The stretch scenes of the source study on a fixed topology: S5 (hybrid
//! stretch, 30 % in 60 steps), S6 (the ξ-relaxation sweep), and held
//! stretches of rheological tissues (stress relaxation; S8).

use crate::dofs::Constraints;
use crate::pipeline::{self, Body, Hooks, Protocol, Remodelling, Simulation, Solved, StepObserver};
use crate::remodel::MapReport;
use crate::solver::NewtonOptions;
use crate::tissue::points::Centres;
use crate::tissue::{Energies, Network, Relaxed, Tissue, TissueSpec};
use monolayer_elements::law::Material;

// Their home is the pipeline (which returns and runs them); the scenes'
// paths of before keep working.
pub use crate::pipeline::{Remodel, SceneError};

/// A remodelled tissue: what [`Remodel::after_step`] hands back.
pub type Remodelled = pipeline::Remodelled<Tissue>;

/// The largest grid a stretch scene builds (nodes): beyond it the node
/// arrays alone would take gigabytes.
pub const MAX_GRID_NODES: usize = 4_000_000;

impl Stretch {
    /// Checks the parameters the tissue builder does not: grid size,
    /// amplitude, stretch and Newton's options.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |name, value: f64, why| Err(SceneError::Parameter { name, value, why });
        let ny = self.grid_y.unwrap_or(self.grid);
        let nodes = Some(self.centres.count(self.grid, ny)).filter(|&n| n < usize::MAX);
        let file = matches!(self.centres, Centres::File { .. });
        if (!file && (self.grid == 0 || ny == 0)) || nodes.is_none_or(|n| n > MAX_GRID_NODES) {
            let why = "≥ 1 square per side, at most MAX_GRID_NODES = 4e6 nodes";
            return bad("grid", self.grid.max(ny) as f64, why);
        }
        if !(self.amplitude.is_finite() && self.amplitude >= 0.0) {
            return bad("amplitude", self.amplitude, "finite and ≥ 0");
        }
        if !(self.stretch.is_finite() && self.stretch > -1.0) {
            return bad("stretch", self.stretch, "finite and > −1");
        }
        if self.steps == 0 {
            return bad("loading.steps", 0.0, "≥ 1");
        }
        let steps = self.steps.checked_add(self.hold_steps);
        if steps.is_none_or(|n| n > super::MAX_STEPS) {
            let why = "loading.steps + loading.hold_steps at most MAX_STEPS = 1e7";
            return if self.hold_steps > self.steps {
                bad("loading.hold_steps", self.hold_steps as f64, why)
            } else {
                bad("loading.steps", self.steps as f64, why)
            };
        }
        match self.newton.first_invalid() {
            Some((name, value, why)) => bad(name, value, why),
            None => Ok(()),
        }
    }
}

/// Where a stretch's grid lies.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Surface {
    /// In the plane (a planar tissue, `Tissue<2>`).
    #[default]
    Plane,
    /// On a half-cylinder of axis `x` whose projection on the plane is the
    /// grid (MODEL.md §13, S4): the grid's `y ∈ [0, H]` becomes the angle
    /// `θ = π y / H` on the radius `R = H/2`, at `(x, R − R cos θ, R sin θ)`
    /// (spacing `π/2` along the arc of an 11 × 10 grid).
    HalfCylinder,
    /// In a plane through the `x` axis tilted by `angle` (radians) about
    /// it: `(x, y cos a, y sin a)` — a planar tissue in space, the
    /// curved-surface code's zero-curvature limit.
    TiltedPlane {
        /// The tilt (radians).
        angle: f64,
    },
}

impl Surface {
    /// Whether the grid stays in the plane (`Tissue<2>`).
    pub fn is_plane(&self) -> bool {
        *self == Surface::Plane
    }

    /// The point in space of the grid point `p` on a grid of height
    /// `height`.
    pub fn place(&self, p: [f64; 2], height: f64) -> [f64; 3] {
        match *self {
            Surface::Plane => [p[0], p[1], 0.0],
            Surface::HalfCylinder => {
                let r = 0.5 * height;
                let theta = std::f64::consts::PI * p[1] / height;
                [p[0], r - r * theta.cos(), r * theta.sin()]
            }
            Surface::TiltedPlane { angle } => [p[0], p[1] * angle.cos(), p[1] * angle.sin()],
        }
    }
}

/// A stretch test on a perturbed grid: the left side held and the right side
/// pulled in `x`, both free to slide in `y` (one node pinned in `y`) — or,
/// on a surface in space, both sides held in every component, the right
/// one moved in `x` (MODEL.md §13: S4's `u_y = u_z = 0` at both ends).
#[derive(Clone, Debug, PartialEq)]
pub struct Stretch {
    /// Grid of `grid × grid` unit squares (`grid` along `x`).
    pub grid: usize,
    /// Squares along `y`, if not `grid`: a rectangular patch (S3: 11×10).
    pub grid_y: Option<usize>,
    /// Perturbation amplitude of the nodes (fraction of the spacing).
    pub amplitude: f64,
    /// Seed of the perturbation.
    pub seed: u64,
    /// What the tissue simulates.
    pub spec: TissueSpec,
    /// Final extension as a fraction of the initial width.
    pub stretch: f64,
    /// Number of load steps.
    pub steps: usize,
    /// Steps at the final extension after loading (stress relaxation).
    pub hold_steps: usize,
    /// Re-triangulate after every step (spec §8); `None`: a fixed topology.
    pub remodel: Option<Remodel>,
    /// `false`: grips on rollers (left side held in `x`, right side pulled
    /// in `x`, both free in `y`). `true`: every boundary node clamped and
    /// moved with the affine stretch `u_x = stretch · (x − x_min)`.
    pub clamped: bool,
    /// In the plane, with `clamped` false: both ends held in every
    /// component (the right one moved in `x`) instead of rollers — the
    /// grips of a stretch on a surface in space, which always has them.
    pub ends_held: bool,
    /// Newton's options.
    pub newton: NewtonOptions,
    /// Automatic load-step cutting: a step whose Newton solve fails is
    /// retried from its start as two half steps (half the displacement
    /// increment and half `Δt` each, each a full step of the laws with its
    /// own commit), recursively, at most `max_cuts` halvings deep (the
    /// smallest sub-step is `2^-max_cuts` of a step). 0: no cutting.
    pub max_cuts: u32,
    /// Each load step's Newton starts from the load-step predictor's state
    /// ([`crate::system::System::predict_extrapolated`]: the free DOFs
    /// extrapolated along the path of the last three equilibria — two
    /// after the second step — by the grips' progress; the first step from
    /// the linearised response to the grips' increment,
    /// [`crate::system::System::predict_linear`]; kept when it lowers the
    /// energy) instead of the last equilibrium with only the grips moved.
    /// Default `true`.
    pub predictor: bool,
    /// Where the grid lies: in the plane, or on a surface in space (run by
    /// [`run_surface_stretch`]).
    pub surface: Surface,
    /// Where the cell centres come from: the perturbed grid of `grid ×
    /// grid_y` squares (default), a hexagonal lattice, or a file.
    pub centres: Centres,
}

/// The default of [`Stretch::max_cuts`].
pub const DEFAULT_MAX_CUTS: u32 = 6;

impl Stretch {
    /// S5 of the source: 10×10 grid (81 cells), 30 % extension in 60 steps.
    pub fn s5(k_nodal: f64, k_vertex: f64, area_penalty: f64) -> Self {
        Stretch {
            grid: 10,
            grid_y: None,
            amplitude: 0.1,
            seed: 1,
            spec: TissueSpec {
                nodal: Network::elastic(k_nodal),
                vertex: Network::elastic(k_vertex),
                area_penalty,
                ..TissueSpec::default()
            },
            stretch: 0.3,
            steps: 60,
            hold_steps: 0,
            remodel: None,
            clamped: false,
            ends_held: false,
            newton: NewtonOptions::scenes(),
            max_cuts: DEFAULT_MAX_CUTS,
            predictor: true,
            surface: Surface::Plane,
            centres: Centres::Square,
        }
    }

    /// S6 of the source: S5's geometry, 30 % in one step, `k_D = 1 − k_V`,
    /// tissue-boundary vertices relaxed with penalty `lambda_xi` (`None`:
    /// every vertex fixed at its barycentre).
    /// The whole stretch in one step makes relaxed vertices slide far: Newton
    /// is given up to 200 iterations.
    pub fn s6(k_vertex: f64, lambda_xi: Option<f64>) -> Self {
        let relaxed = if lambda_xi.is_some() {
            Relaxed::TissueBoundary
        } else {
            Relaxed::None
        };
        Stretch {
            steps: 1,
            newton: NewtonOptions {
                max_iterations: 200,
                ..NewtonOptions::scenes()
            },
            spec: TissueSpec {
                nodal: Network::elastic(1.0 - k_vertex),
                vertex: Network::elastic(k_vertex),
                area_penalty: 0.0,
                relaxed,
                xi_penalty: lambda_xi.unwrap_or(0.0),
                ..TissueSpec::default()
            },
            ..Self::s5(1.0, 1.0, 0.0)
        }
    }
}

impl Stretch {
    /// A hybrid patch of S5's geometry with active bars in both networks
    /// (`k_D = 1`, `k_V = 0.5`, rate `gamma`, homeostatic strain `eps_c`),
    /// stretched by 10 % in one step of `Δt = 1` and held for `hold` steps,
    /// its whole boundary clamped (a contractile tissue with free edges
    /// would keep contracting: it is a fluid).
    pub fn held_active(gamma: f64, eps_c: f64, hold: usize) -> Self {
        let active = Material::Active { gamma, eps_c };
        Stretch {
            clamped: true,
            stretch: 0.1,
            steps: 1,
            hold_steps: hold,
            spec: TissueSpec {
                nodal: Network::of(1.0, active),
                vertex: Network::of(0.5, active),
                dt: 1.0,
                ..TissueSpec::default()
            },
            ..Self::s5(1.0, 1.0, 0.0)
        }
    }

    /// S8 of the source, hybrid network: power-law nodal bars
    /// (`k_D = 0.0049`, `γ_D = 450`, `ε_cD = 0.004`) and double-branched
    /// vertex bars — a power law (`k_V1 = 0.0008`, `γ_V1 = 0.15`,
    /// `ε_cV1 = 0.03`) in parallel with an elastic spring (`k_V2 = 0.004`),
    /// `n = 4` — stretched by 10 % in one step and held, `Δt = 0.25 s`, for
    /// `hold` steps. (The source gives no stretch or time step.)
    pub fn s8_hybrid(hold: usize) -> Self {
        let power = |gamma, eps_c| Material::PowerLaw {
            gamma,
            eps_c,
            n: 4.0,
        };
        Stretch {
            stretch: 0.1,
            steps: 1,
            hold_steps: hold,
            spec: TissueSpec {
                nodal: Network::of(0.0049, power(450.0, 0.004)),
                vertex: Network::of(0.0008, power(0.15, 0.03)).and(0.004, Material::Elastic),
                dt: 0.25,
                ..TissueSpec::default()
            },
            ..Self::s5(1.0, 1.0, 0.0)
        }
    }
}

/// One converged load step.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StretchStep {
    /// Step number, 1-based.
    pub step: usize,
    /// Time at the end of the step (`step · Δt`).
    pub time: f64,
    /// Prescribed extension of the right side.
    pub u_x: f64,
    /// Total reaction `R_x` on the right side.
    pub reaction: f64,
    /// Energy per network.
    pub energies: Energies,
    /// Newton iterations (summed over the converged sub-steps if the step
    /// was cut).
    pub iterations: usize,
    /// Numeric factorisations Newton attempted in the step
    /// ([`Solved::factorizations`](crate::pipeline::Solved::factorizations)).
    #[serde(default)]
    pub factorizations: usize,
    /// Load-step cuts: how many times a failed (sub-)step was halved (0: the
    /// step converged at once).
    pub cuts: u32,
    /// Equilibrium measure of the nodal network.
    pub e_nodal: f64,
    /// Equilibrium measure of the vertex network.
    pub e_vertex: f64,
    /// `E_V` over the tissue-boundary vertices only (where S6 relaxes).
    pub e_vertex_boundary: f64,
    /// Largest relative cell-area change `|A/A0 − 1|`.
    pub max_area_change: f64,
    /// Mean relative cell-area change `|A/A0 − 1|`.
    pub mean_area_change: f64,
    /// Nodal bars born + died in the remodelling after this step.
    pub nodal_events: usize,
    /// Vertex bars born + died in the remodelling after this step.
    pub vertex_events: usize,
    /// The smallest barycentric coordinate of the relaxed vertices
    /// (negative: one left its triangle); `None` without relaxed vertices.
    pub min_barycentric: Option<f64>,
    /// Nodal triangles inverted (or degenerate) in the plane; `None` on a
    /// surface.
    pub inverted_triangles: Option<usize>,
    /// Cells with area ≤ 0 in the plane; `None` on a surface.
    pub nonpositive_cells: Option<usize>,
    /// Of the nodal bars born, those closer to the stretch axis `x` than
    /// across it in the initial configuration (`|Δx| ≥ |Δ⊥|`).
    pub born_axial: usize,
    /// Of the nodal bars born, those across the stretch (on a cylinder:
    /// circumferential).
    pub born_transversal: usize,
    /// The Equilibrium-Preserving Map of that remodelling, if one ran.
    pub map: Option<MapReport>,
}

/// A finished stretch run.
pub type StretchRun = pipeline::Run<StretchStep>;

/// The width of a stretch's grips: the nodes within it of the smallest
/// (largest) initial `x` are the left (right) grip. Half the spacing of the
/// centres: ½ on the grids of unit spacing, half the mean nearest-neighbour
/// distance of a file's centres (over the edges of `tissue`'s
/// triangulation), whatever their unit.
pub fn grip_band<const D: usize>(scene: &Stretch, tissue: &Tissue<D>) -> f64 {
    if !matches!(scene.centres, Centres::File { .. }) {
        return 0.5;
    }
    let mut nearest = vec![f64::INFINITY; tissue.nodes.len()];
    for e in tissue.topology.edges() {
        let [a, b] = e.nodes.map(|n| n as usize);
        let (p, q) = (&tissue.nodes[a], &tissue.nodes[b]);
        let d = (0..D).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt();
        nearest[a] = nearest[a].min(d);
        nearest[b] = nearest[b].min(d);
    }
    let finite: Vec<f64> = nearest.into_iter().filter(|d| d.is_finite()).collect();
    0.5 * finite.iter().sum::<f64>() / finite.len() as f64
}

/// The left and right grips of `tissue` at band `band`
/// ([`grip_band`]), refused when either is empty or they share a node.
fn checked_grips<const D: usize>(
    scene: &Stretch,
    tissue: &Tissue<D>,
    band: f64,
) -> Result<(), SceneError> {
    let key = if matches!(scene.centres, Centres::File { .. }) {
        "geometry.nodes"
    } else {
        "geometry.grid"
    };
    let (left, right) = (tissue.left_side(band), tissue.right_side(band));
    let invalid = |why| Err(SceneError::Invalid { key, why });
    if left.is_empty() || right.is_empty() {
        return invalid(format!(
            "a grip holds no node (the nodes within {band:e} of the smallest and the largest x)"
        ));
    }
    let mut in_left = vec![false; tissue.nodes.len()];
    left.iter().for_each(|&i| in_left[i] = true);
    if let Some(&i) = right.iter().find(|&&i| in_left[i]) {
        return invalid(format!(
            "the left and right grips (the nodes within {band:e} of the smallest and the \
             largest x: half the centres' spacing) share node {i} at x = {:e}: the tissue is \
             too narrow to be stretched ({} of its {} nodes in both)",
            tissue.nodes[i][0],
            right.iter().filter(|&&j| in_left[j]).count(),
            tissue.nodes.len()
        ));
    }
    Ok(())
}

/// Grip constraints of a stretch on `tissue`'s DOF layout, the nodes
/// whose `x` the stretch moves, and the right side's nodes (whose reaction
/// it reports); the grips are [`grip_band`] wide.
pub fn grips<const D: usize>(
    scene: &Stretch,
    tissue: &Tissue<D>,
) -> (Constraints, Vec<usize>, Vec<usize>) {
    grips_within(scene, tissue, grip_band(scene, tissue))
}

/// [`grips`] `band` wide.
pub fn grips_within<const D: usize>(
    scene: &Stretch,
    tissue: &Tissue<D>,
    band: f64,
) -> (Constraints, Vec<usize>, Vec<usize>) {
    let (left, right) = (tissue.left_side(band), tissue.right_side(band));
    let mut constraints = tissue.no_constraints();
    let moved = if scene.clamped {
        tissue.boundary_nodes()
    } else {
        right.clone()
    };
    if scene.clamped {
        moved.iter().for_each(|&i| constraints.fix_node(i));
    } else if scene.ends_held || D == 3 {
        // in space: both ends held in every component (rollers would leave
        // the tissue free to move out of the plane of the grips)
        left.iter()
            .chain(&right)
            .for_each(|&i| constraints.fix_node(i));
    } else {
        // grips on rollers: both sides held in x only, free to contract
        // laterally; one node pinned in y removes the rigid translation.
        left.iter()
            .chain(&right)
            .for_each(|&i| constraints.fix_component(i, 0));
        if let Some(&pin) = left
            .iter()
            .min_by(|&&a, &&b| tissue.nodes[a][1].total_cmp(&tissue.nodes[b][1]))
        {
            constraints.fix_component(pin, 1);
        }
    }
    (constraints, moved, right)
}

/// The stretch scene as the pipeline runs it: the grips and the rows; in
/// the plane (`D = 2`) or on a surface in space (`D = 3`).
pub struct StretchProtocol<'a, const D: usize = 2> {
    scene: &'a Stretch,
    /// The moved nodes, their initial `x` and their displacement at full
    /// stretch.
    moved: Vec<usize>,
    x0: Vec<f64>,
    full: Vec<f64>,
    right: Vec<usize>,
    /// The initial node positions.
    reference: Vec<[f64; D]>,
    /// The grips' width ([`grip_band`] of the initial tissue).
    band: f64,
}

impl<'a, const D: usize> StretchProtocol<'a, D> {
    /// The protocol of `scene` (validated when it builds its tissue).
    pub fn new(scene: &'a Stretch) -> Self {
        Self {
            scene,
            moved: Vec::new(),
            x0: Vec::new(),
            full: Vec::new(),
            right: Vec::new(),
            reference: Vec::new(),
            band: 0.5,
        }
    }

    /// The fraction of the full stretch at the end of `step`.
    fn fraction(&self, step: usize) -> f64 {
        step.min(self.scene.steps) as f64 / self.scene.steps.max(1) as f64
    }
}

impl<const D: usize> Protocol for StretchProtocol<'_, D>
where
    Tissue<D>: Body<Remodel = Remodel>,
{
    type Record = StretchStep;
    type Body = Tissue<D>;

    fn tissue(&mut self) -> Result<Tissue<D>, SceneError> {
        let scene = self.scene;
        scene.validate()?;
        if D == 2 && !scene.surface.is_plane() {
            return Err(SceneError::Unsupported(
                "a stretch on a surface in space in the plane (run it with run_surface_stretch)",
            ));
        }
        let height = scene.grid_y.unwrap_or(scene.grid) as f64;
        let points: Vec<[f64; D]> = scene
            .centres
            .points(
                scene.grid,
                scene.grid_y.unwrap_or(scene.grid),
                scene.amplitude,
                scene.seed,
            )
            .into_iter()
            .map(|p| {
                let q = scene.surface.place(p, height);
                std::array::from_fn(|k| q[k])
            })
            .collect();
        let tissue = Tissue::new(points, scene.spec.clone())?;
        self.band = grip_band(scene, &tissue);
        checked_grips(scene, &tissue, self.band)?;
        let (_, moved, right) = grips_within(scene, &tissue, self.band);
        let x_min = tissue
            .nodes
            .iter()
            .map(|p| p[0])
            .fold(f64::INFINITY, f64::min);
        self.x0 = moved.iter().map(|&i| tissue.nodes[i][0]).collect();
        let width = scene.centres.width(scene.grid);
        // displacement of a moved node at full stretch
        self.full = self
            .x0
            .iter()
            .map(|&x| {
                if scene.clamped {
                    scene.stretch * (x - x_min)
                } else {
                    scene.stretch * width
                }
            })
            .collect();
        (self.moved, self.right) = (moved, right);
        self.reference = tissue.nodes.clone();
        Ok(tissue)
    }

    fn steps(&self) -> usize {
        self.scene.steps + self.scene.hold_steps
    }

    fn newton(&self) -> &NewtonOptions {
        &self.scene.newton
    }

    fn max_cuts(&self) -> u32 {
        self.scene.max_cuts
    }

    fn predictor(&self) -> bool {
        self.scene.predictor
    }

    fn remodel(&self) -> Option<Remodel> {
        self.scene.remodel
    }

    fn constraints(&self, tissue: &Tissue<D>) -> Constraints {
        grips_within(self.scene, tissue, self.band).0
    }

    fn span(&self, step: usize) -> (f64, f64) {
        (self.fraction(step - 1), self.fraction(step))
    }

    /// Puts the moved nodes at `at` of the full stretch.
    fn load(&mut self, _step: usize, at: f64, sim: &mut Simulation<Tissue<D>>) {
        for ((&i, &x), &d) in self.moved.iter().zip(&self.x0).zip(&self.full) {
            sim.state[sim.tissue.dofs.node(i, 0)] = x + d * at;
        }
    }

    fn record(&mut self, step: usize, sim: &Simulation<Tissue<D>>, solved: &Solved) -> StretchStep {
        let (tissue, model, u) = (&sim.tissue, sim.system.model(), &sim.state);
        let residual = sim.system.residual(u);
        let changes: Vec<f64> = tissue
            .cell_areas(u)
            .iter()
            .zip(tissue.topology.cells())
            .map(|(a, c)| (a / tissue.area0[c.node as usize] - 1.0).abs())
            .collect();
        let mut boundary = vec![false; tissue.topology.triangles().len()];
        tissue
            .topology
            .boundary_triangles()
            .iter()
            .for_each(|&t| boundary[t as usize] = true);
        let scene = self.scene;
        StretchStep {
            step,
            time: crate::output::step_time(step, scene.spec.dt),
            u_x: scene.stretch * scene.centres.width(scene.grid) * self.fraction(step),
            reaction: tissue.reaction_x(&residual, &self.right),
            energies: tissue.energies(model, u),
            iterations: solved.iterations,
            factorizations: solved.factorizations,
            cuts: solved.cuts,
            e_nodal: tissue.e_nodal(model, u, sim.system.constraints()),
            e_vertex: tissue.e_vertex(model, u),
            e_vertex_boundary: tissue.e_vertex_over(model, u, |t| boundary[t]),
            max_area_change: changes.iter().copied().fold(0.0, f64::max),
            mean_area_change: changes.iter().sum::<f64>() / changes.len().max(1) as f64,
            nodal_events: 0,
            vertex_events: 0,
            min_barycentric: tissue.min_barycentric(u),
            inverted_triangles: tissue.inverted_triangles(u),
            nonpositive_cells: tissue.nonpositive_cells(u),
            born_axial: 0,
            born_transversal: 0,
            map: None,
        }
    }

    fn remodelled(&self, record: &mut StretchStep, r: &Remodelling) {
        (record.nodal_events, record.vertex_events, record.map) =
            (r.nodal_events, r.vertex_events, r.map.clone());
        let axial = r
            .nodal_born
            .iter()
            .filter(|&&[a, b]| {
                let (p, q) = (&self.reference[a as usize], &self.reference[b as usize]);
                let across = (1..D).map(|k| (q[k] - p[k]).powi(2)).sum::<f64>().sqrt();
                (q[0] - p[0]).abs() >= across
            })
            .count();
        (record.born_axial, record.born_transversal) = (axial, r.nodal_born.len() - axial);
    }
}

/// Runs a stretch scene.
pub fn run_stretch(scene: &Stretch) -> Result<StretchRun, SceneError> {
    run_stretch_with(scene, &mut |_, _, _, _| {})
}

/// Runs a stretch scene; `observe` sees every step (for output).
pub fn run_stretch_with(
    scene: &Stretch,
    observe: &mut super::OnStep<'_, StretchStep>,
) -> Result<StretchRun, SceneError> {
    run_stretch_with_hooks(scene, &mut (), observe)
}

/// Runs a stretch scene with the user's `hooks` (their own element sets,
/// see [`crate::pipeline::Hooks`]); `observe` sees every step.
pub fn run_stretch_with_hooks<H: Hooks + ?Sized, O: StepObserver<StretchStep> + ?Sized>(
    scene: &Stretch,
    hooks: &mut H,
    observe: &mut O,
) -> Result<StretchRun, SceneError> {
    pipeline::run(&mut StretchProtocol::<2>::new(scene), hooks, observe)
}

/// A finished stretch on a surface in space.
pub type SurfaceStretchRun = pipeline::Run<StretchStep, Tissue<3>>;

/// Runs a stretch scene on its surface in space ([`Stretch::surface`]; a
/// planar grid is then the plane `z = 0` of space).
pub fn run_surface_stretch(scene: &Stretch) -> Result<SurfaceStretchRun, SceneError> {
    run_surface_stretch_with_hooks(scene, &mut (), &mut ())
}

/// [`run_surface_stretch`] with the user's `hooks`; `observe` sees every
/// step.
pub fn run_surface_stretch_with_hooks<
    H: Hooks<Tissue<3>> + ?Sized,
    O: StepObserver<StretchStep, Tissue<3>> + ?Sized,
>(
    scene: &Stretch,
    hooks: &mut H,
    observe: &mut O,
) -> Result<SurfaceStretchRun, SceneError> {
    pipeline::run(&mut StretchProtocol::<3>::new(scene), hooks, observe)
}

impl super::kind::SceneKind for Stretch {
    fn table(&self) -> &'static str {
        "loading"
    }

    fn validate(&self) -> Result<(), SceneError> {
        Stretch::validate(self)
    }

    fn steps(&self) -> usize {
        self.steps + self.hold_steps
    }

    fn describe(&self) -> String {
        format!("stretch {} ({} held)", self.stretch, self.hold_steps)
    }

    fn remodels(&self) -> bool {
        self.remodel.is_some()
    }

    fn nodes(&self) -> usize {
        self.centres
            .count(self.grid, self.grid_y.unwrap_or(self.grid))
    }

    fn prepare(&self) -> Result<super::kind::Prepared, SceneError> {
        use super::kind::prepared;
        if self.surface.is_plane() {
            prepared(StretchProtocol::<2>::new(self), |t| t.nodes.len())
        } else {
            prepared(StretchProtocol::<3>::new(self), |t| t.nodes.len())
        }
    }

    fn run_with_hooks(&self, hooks: &mut dyn pipeline::SceneHooks) -> Result<(), SceneError> {
        if self.surface.is_plane() {
            run_stretch_with_hooks(self, hooks, &mut ()).map(|_| ())
        } else {
            run_surface_stretch_with_hooks(self, hooks, &mut ()).map(|_| ())
        }
    }

    fn write_template(&self, w: &mut dyn super::kind::TemplateWriter) -> Result<(), String> {
        w.table("geometry");
        w.centres(
            &self.centres,
            self.grid,
            Some(self.grid_y),
            self.amplitude,
            self.seed,
        )?;
        match self.surface {
            Surface::Plane => w.string("surface", "plane"),
            Surface::HalfCylinder => w.string("surface", "half-cylinder"),
            Surface::TiltedPlane { angle } => {
                w.string("surface", "tilted-plane");
                w.float("tilt", angle);
            }
        }
        w.tissue(&self.spec)?;
        w.table("loading");
        w.float("stretch", self.stretch);
        w.int("steps", self.steps);
        w.int("hold_steps", self.hold_steps);
        w.bool("clamped", self.clamped);
        w.bool("ends_held", self.ends_held);
        w.int("max_cuts", self.max_cuts as usize);
        w.bool("predictor", self.predictor);
        w.remodel(self.remodel.as_ref());
        w.newton(&self.newton);
        Ok(())
    }

    fn last_phase(&mut self) -> Option<&mut usize> {
        Some(&mut self.hold_steps)
    }

    fn load_key(&self) -> String {
        format!("loading.stretch (= {:?})", self.stretch)
    }

    fn phases(&self) -> Vec<(&'static str, &'static str, usize)> {
        let (steps, hold) = (self.steps, self.hold_steps);
        vec![("loading", "steps", steps), ("loading", "hold_steps", hold)]
    }

    fn time_step(&self) -> Option<f64> {
        Some(self.spec.dt)
    }

    fn tissue_spec(&self) -> Option<&crate::tissue::TissueSpec> {
        Some(&self.spec)
    }

    fn run_in(&self, folder: &mut dyn super::RunFolder) {
        folder.stretch(self)
    }
}
