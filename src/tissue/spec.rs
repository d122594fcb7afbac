//! What a tissue is asked to be ([`TissueSpec`]): its two bar networks
//! and their branches' laws, the relaxed vertices, the area transfer at a
//! remodelling, the wound; and why a tissue could not be built
//! ([`TissueError`]).

use crate::model::ConnectivityError;
use crate::solver::ModePenalty;
use crate::topology::TopologyError;
use crate::topology::mlle::{EmbeddingError, Normalisation};
use monolayer_elements::law::{AnyLaw, LawError, Material};

/// The law of the tissue's bars: one type for every branch of every
/// network, so that a network's branch is one element set.
pub type TissueLaw = AnyLaw;

/// Names of the element sets a tissue may hold.
pub mod sets {
    /// Nodal bars (cell centre to cell centre), first branch.
    pub const NODAL: &str = "nodal bars";
    /// Vertex bars (cell boundaries), first branch.
    pub const VERTEX: &str = "vertex bars";
    /// Cell-area penalties.
    pub const AREA: &str = "cell areas";
    /// ξ-penalties of relaxed vertices.
    pub const XI: &str = "xi penalties";

    /// The set of branch `b` (0-based) of the network whose first branch is
    /// named `first`: `"nodal bars"`, `"nodal bars #2"`, …
    pub fn branch(first: &str, b: usize) -> String {
        if b == 0 {
            first.to_string()
        } else {
            format!("{first} #{}", b + 1)
        }
    }
}

/// One branch of a bar network: a material with its stiffness on every bar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Branch {
    /// Stiffness `k` (a dashpot ignores it).
    pub k: f64,
    /// The material law.
    pub material: Material,
}

/// A bar network (nodal or vertex): branches in parallel on the same bars —
/// none (no bars at all), one (a plain network), or more (double-branched
/// bars such as a power law in parallel with an elastic spring).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Network {
    /// The branches.
    pub branches: Vec<Branch>,
}

impl Network {
    /// No bars.
    pub fn none() -> Self {
        Self::default()
    }

    /// Elastic bars of stiffness `k`; none if `k == 0`.
    pub fn elastic(k: f64) -> Self {
        Self::of(k, Material::Elastic)
    }

    /// Bars of one material; none if `k == 0` (and the material is not a
    /// dashpot).
    pub fn of(k: f64, material: Material) -> Self {
        let keep = k != 0.0 || matches!(material, Material::Dashpot { .. });
        Self {
            branches: if keep {
                vec![Branch { k, material }]
            } else {
                Vec::new()
            },
        }
    }

    /// Adds a branch in parallel.
    pub fn and(mut self, k: f64, material: Material) -> Self {
        self.branches.push(Branch { k, material });
        self
    }

    /// Whether the network has no bars.
    pub fn is_empty(&self) -> bool {
        self.branches.is_empty()
    }
}

/// Which vertices carry ξ as unknowns.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Relaxed {
    /// None: every vertex at the barycentre of its triangle.
    #[default]
    None,
    /// Vertices of triangles with an edge on the tissue boundary.
    TissueBoundary,
    /// The vertices of these triangles.
    Triangles(Vec<u32>),
    /// Every vertex (with `k_D = 0`: a vertex model).
    All,
    /// The wound-edge vertices: those of triangles with both an ablated and
    /// an intact node (the ends of the wound-ring vertex bars; see
    /// [`Wound`]).
    WoundEdge,
}

/// What a cell's reference area does when remodelling changes its ring.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AreaTransfer {
    /// The cell keeps `A_0` (spec §8): its pressure jumps with its new ring.
    #[default]
    KeepReference,
    /// `A_0` moves with the ring so that `A − A_0` — the pressure — is
    /// continuous: the Equilibrium-Preserving Map's idea applied to the
    /// area terms, which the map itself cannot change.
    KeepPressure,
}

/// When a remodelled tissue's topology changes (MODEL.md §12b.9).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RemodelEvents {
    /// At the events of the motion: a step whose end state has another
    /// topology is split where the straight path from its start first
    /// changes it, remodelled there and continued on the new topology, so
    /// the flip rate follows the motion and not the step.
    #[default]
    InStep,
    /// Once after every converged step (the source's): the tissue moves a
    /// whole step on the topology of its start.
    PerStep,
}

/// An ablation (spec §8b): the ablated cells (nodes), what happens to the
/// wound interior, and the contractility of the wound ring.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wound {
    /// The ablated cells.
    pub ablated: Vec<u32>,
    /// Stiffness factor of the wound interior: nodal bars with an ablated
    /// end, vertex bars between two ablated cells (source: 0.1).
    pub stiffness: f64,
    /// Factor on the homeostatic strain `ε_c` of the wound-ring vertex bars
    /// (those between an ablated and an intact cell); 1 leaves them as they
    /// are.
    pub ring_contractility: f64,
}

impl Default for Wound {
    fn default() -> Self {
        Self {
            ablated: Vec::new(),
            stiffness: 0.1,
            ring_contractility: 1.0,
        }
    }
}

/// Where a bar sits relative to the wound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WoundPart {
    /// Away from the wound.
    Intact,
    /// In the wound interior.
    Interior,
    /// On the wound ring (vertex bars between an ablated and an intact cell).
    Ring,
}

impl Branch {
    /// The branch with its stiffness scaled by `factor`.
    pub fn stiffer(mut self, factor: f64) -> Self {
        self.k *= factor;
        if let Material::Dashpot { eta } = &mut self.material {
            *eta *= factor;
        }
        self
    }

    /// The branch with its homeostatic strain scaled by `factor` (active and
    /// power laws; others unchanged).
    pub fn more_contractile(mut self, factor: f64) -> Self {
        match &mut self.material {
            Material::Active { eps_c, .. } | Material::PowerLaw { eps_c, .. } => *eps_c *= factor,
            _ => {}
        }
        self
    }
}

/// What a tissue simulates. An empty network or a zero penalty builds no
/// element.
#[derive(Clone, Debug, PartialEq)]
pub struct TissueSpec {
    /// The nodal-bar network (`k_D`).
    pub nodal: Network,
    /// The vertex-bar network (`k_V`).
    pub vertex: Network,
    /// Area penalty `λ_A` (0: no area elements).
    pub area_penalty: f64,
    /// The ξ-relaxed vertices.
    pub relaxed: Relaxed,
    /// ξ-penalty `λ_ξ` of relaxed vertices.
    pub xi_penalty: f64,
    /// Boundary-filter tolerance on `q = 2r/R`.
    pub tol_r: f64,
    /// Remodelling hysteresis (radians): 0 re-triangulates from scratch
    /// after every step; a positive angle keeps the previous topology's
    /// edges until their opposite angles exceed `π` by more than it (see
    /// [`Topology::build_with_hysteresis`](crate::topology::Topology::build_with_hysteresis)).
    pub flip_hysteresis: f64,
    /// When remodelling changes the topology: inside the step at the
    /// events of the motion, or once after it.
    pub remodel_events: RemodelEvents,
    /// What a cell's reference area does when remodelling changes its ring.
    pub area_transfer: AreaTransfer,
    /// Initial strain of the vertex bars: rest lengths `l0/(1 + ε0)`
    /// (positive: a line tension, as in vertex models).
    pub vertex_prestrain: f64,
    /// Time step `Δt` of the laws that evolve in time.
    pub dt: f64,
    /// The ablation, if any.
    pub wound: Wound,
    /// θ of the θ-scheme.
    pub theta: f64,
    /// On a surface in space: the neighbours of each node in its 2D
    /// embedding (MLLE's `k`, MODEL.md §13: 8).
    pub embedding_neighbours: usize,
    /// On a surface in space: how the embedding's coordinates are scaled —
    /// to match the neighbour distances (ours: close to isometric on a
    /// developable surface) or to unit covariance (the source's).
    pub embedding_normalisation: Normalisation,
    /// On a surface in space: the penalty on the networks' zero-energy
    /// modes (MODEL.md §13; `None`: none — the tangent is then singular).
    /// Ignored in the plane.
    pub mode_penalty: Option<ModePenalty>,
    /// Relaxed vertices stay inside their triangles (MODEL.md §6): each
    /// ξ-penalty gets the bound `½ κ Σ max(0, δ − b_i)²` on the vertex's
    /// barycentric coordinates, `δ` = [`XI_MARGIN`], `κ` =
    /// [`XI_BOUND_FACTOR`] × the largest stiffness of the tissue
    /// (`k` of any branch, `λ_A`, `λ_ξ`). `false`: no bound (the source,
    /// whose vertices may leave their triangles).
    pub xi_bound: bool,
    /// A converged step that leaves a nodal triangle inverted or a cell
    /// with area ≤ 0 fails the run (its frame written first); `false`
    /// (the default): such steps are counted in the series and the
    /// summary and reported as a warning.
    pub fail_on_inversion: bool,
}

/// The margin `δ` of the ξ bound ([`TissueSpec::xi_bound`]): the bound acts
/// on a barycentric coordinate below it.
pub const XI_MARGIN: f64 = 0.01;

/// `κ` of the ξ bound over the tissue's largest stiffness: the forces that
/// push a vertex out are of the order of that stiffness, so the bound is
/// crossed by about `δ / XI_BOUND_FACTOR`-ths of it — well inside the
/// margin.
pub const XI_BOUND_FACTOR: f64 = 1e4;

impl Default for TissueSpec {
    fn default() -> Self {
        Self {
            nodal: Network::elastic(1.0),
            vertex: Network::elastic(1.0),
            area_penalty: 0.0,
            relaxed: Relaxed::None,
            xi_penalty: 1.0,
            tol_r: 0.54,
            flip_hysteresis: 0.0,
            remodel_events: RemodelEvents::InStep,
            area_transfer: AreaTransfer::KeepReference,
            vertex_prestrain: 0.0,
            dt: 1.0,
            wound: Wound::default(),
            theta: 0.5,
            embedding_neighbours: 8,
            embedding_normalisation: Normalisation::NeighbourDistances,
            mode_penalty: Some(ModePenalty::default()),
            xi_bound: true,
            fail_on_inversion: false,
        }
    }
}

/// Why a tissue could not be built.
#[derive(Debug, thiserror::Error)]
pub enum TissueError {
    /// The triangulation failed (coincident nodes, …).
    #[error(transparent)]
    Topology(#[from] TopologyError),
    /// A parameter is out of range.
    #[error("tissue parameter {name} = {value} is invalid: {why}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// A triangle named in the relaxed set does not exist.
    #[error("relaxed triangle {0} does not exist")]
    NoSuchTriangle(u32),
    /// A bar law's parameters are invalid.
    #[error("{network} network, branch {branch}: {source}")]
    Law {
        /// "nodal" or "vertex".
        network: &'static str,
        /// 1-based branch.
        branch: usize,
        /// The law's complaint.
        source: LawError,
    },
    /// Internal connectivity error (a bug).
    #[error(transparent)]
    Connectivity(#[from] ConnectivityError),
    /// A cell or bar is degenerate in the initial configuration.
    #[error("degenerate initial geometry: {0}")]
    Degenerate(String),
    /// The 2D embedding of a surface's nodes failed.
    #[error("embedding of the surface: {0}")]
    Embedding(#[from] EmbeddingError),
    /// A topology given for other nodes ([`Tissue::with_topology`](super::Tissue::with_topology)).
    #[error("the topology has {topology} nodes, the tissue {nodes}")]
    TopologyMismatch {
        /// Nodes of the topology.
        topology: usize,
        /// Nodes given.
        nodes: usize,
    },
}
