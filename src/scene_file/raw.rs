//! The scene file as written: serde structs of its tables, every value
//! kept with its span so that a conversion error names its line.

use serde::Deserialize;
use toml::Spanned;

pub(super) type F = Spanned<f64>;
pub(super) type I = Spanned<i64>;
pub(super) type S = Spanned<String>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct File {
    pub(super) geometry: Geometry,
    pub(super) tissue: TissueRaw,
    pub(super) loading: Option<Loading>,
    pub(super) wound: Option<WoundRaw>,
    pub(super) force: Option<ForceRaw>,
    pub(super) remodel: Option<RemodelRaw>,
    pub(super) newton: Option<NewtonRaw>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Geometry {
    pub(super) grid: Option<I>,
    pub(super) grid_y: Option<I>,
    pub(super) grid_z: Option<I>,
    pub(super) surface: Option<S>,
    pub(super) tilt: Option<F>,
    pub(super) amplitude: Option<F>,
    pub(super) seed: Option<I>,
    pub(super) lattice: Option<S>,
    pub(super) nodes: Option<S>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TissueRaw {
    pub(super) area_penalty: Option<F>,
    pub(super) xi_penalty: Option<F>,
    pub(super) relaxed: Option<S>,
    pub(super) tol_r: Option<F>,
    pub(super) dt: Option<F>,
    pub(super) theta: Option<F>,
    pub(super) vertex_prestrain: Option<F>,
    pub(super) flip_hysteresis: Option<F>,
    pub(super) area_transfer: Option<S>,
    pub(super) remodel_events: Option<S>,
    pub(super) xi_bound: Option<bool>,
    pub(super) fail_on_inversion: Option<bool>,
    #[serde(default)]
    pub(super) nodal: Vec<BranchRaw>,
    #[serde(default)]
    pub(super) vertex: Vec<BranchRaw>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BranchRaw {
    pub(super) k: Option<F>,
    pub(super) law: S,
    pub(super) gamma: Option<F>,
    pub(super) eps_c: Option<F>,
    pub(super) n: Option<F>,
    pub(super) eta: Option<F>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Loading {
    pub(super) stretch: F,
    pub(super) steps: I,
    pub(super) hold_steps: Option<I>,
    pub(super) clamped: Option<bool>,
    pub(super) ends_held: Option<bool>,
    pub(super) max_cuts: Option<I>,
    pub(super) predictor: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ForceRaw {
    pub(super) total: F,
    pub(super) steps: I,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct WoundRaw {
    pub(super) contract_steps: I,
    pub(super) ablated_cells: Option<I>,
    pub(super) centre_x: Option<F>,
    pub(super) centre_y: Option<F>,
    pub(super) cells: Option<Spanned<Vec<i64>>>,
    pub(super) polygon: Option<Spanned<Vec<[f64; 2]>>>,
    pub(super) discs: Option<Spanned<Vec<[f64; 3]>>>,
    pub(super) interior_stiffness: F,
    pub(super) ring_delay: I,
    pub(super) ring_factor: Option<F>,
    pub(super) ring_schedule: Option<Spanned<Vec<[f64; 2]>>>,
    pub(super) heal_steps: I,
    pub(super) clamped_rows: Option<I>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RemodelRaw {
    pub(super) policy: S,
    pub(super) map: S,
    pub(super) regularisation: Option<S>,
    pub(super) discrepancy: Option<F>,
    pub(super) prior: Option<S>,
    pub(super) map_scope: Option<S>,
    pub(super) map_rings: Option<I>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NewtonRaw {
    pub(super) residual_tol: Option<F>,
    pub(super) step_tol: Option<F>,
    pub(super) force_scale: Option<F>,
    pub(super) length_scale: Option<F>,
    pub(super) max_iterations: Option<I>,
    pub(super) line_search: Option<bool>,
    pub(super) armijo: Option<F>,
    pub(super) min_step: Option<F>,
    pub(super) keep_factorization: Option<F>,
    pub(super) keep_factorization_from: Option<I>,
    pub(super) trust_region: Option<bool>,
    pub(super) criterion: Option<S>,
    pub(super) relative: Option<bool>,
}
