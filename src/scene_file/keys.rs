//! Every key of the scene-file format, documented once: what
//! `monolayer keys` prints (docs/SCENES.md is its output, checked by a
//! test), what `monolayer template` writes as comments, what the tests
//! check the parser's tables against.
//!
//! Defaults are read from the library's own defaults (not copied), so the
//! documentation cannot drift from what a file without the key gets.

use crate::scenes::stretch::DEFAULT_MAX_CUTS;
use crate::solver::{Armijo, NewtonOptions};
use crate::tissue::TissueSpec;

/// One key of a scene file.
pub struct Key {
    /// Its table (`tissue.nodal` for the entries of `[[tissue.nodal]]`).
    pub table: &'static str,
    /// Its name in the table.
    pub name: &'static str,
    /// TOML type: `integer`, `float`, `string`, `bool`.
    pub kind: &'static str,
    /// The values accepted.
    pub range: &'static str,
    /// Its value when absent (`None`: required).
    pub default: Option<fn() -> String>,
    /// Its unit (see [`UNITS`]); empty for a dimensionless value.
    pub unit: &'static str,
    /// What it means.
    pub meaning: &'static str,
}

/// The units of the model, as [`Key::unit`] names them.
pub const UNITS: &str = "The model is written in units of its own: lengths in `ℓ`, the side of \
one grid square (the initial distance between neighbouring cell centres), energies in `E`, \
times in `T` (the unit of `tissue.dt`; the source's wound scene reads it as minutes, its \
stress relaxation as seconds). Forces are `E/ℓ`; a bar's stiffness `k` is an energy (its \
energy is `½ k ε²` with the strain `ε = l/L − 1`).";

/// The tables, in the order a file lists them, with what each is for.
pub const TABLES: &[(&str, &str)] = &[
    ("geometry", "required: the cells' initial centres"),
    ("tissue", "required: the elements and their parameters"),
    (
        "tissue.nodal",
        "`[[tissue.nodal]]`, zero or more parallel branches of every nodal bar; none: no nodal bars",
    ),
    (
        "tissue.vertex",
        "`[[tissue.vertex]]`, zero or more parallel branches of every vertex bar; none: no vertex bars",
    ),
    (
        "loading",
        "a stretch scene (S3–S6, S8): the right side pulled, the left side held",
    ),
    (
        "force",
        "an extension scene (S1; S2 with `geometry.grid_z`): an end force ramped, the left side clamped",
    ),
    (
        "wound",
        "a wound-healing scene (S7): the whole boundary clamped, central cells ablated",
    ),
    ("remodel", "optional; absent: a fixed topology"),
    (
        "newton",
        "optional, [loading] and [wound] scenes: the Newton solver of every step (defaults of `NewtonOptions::source()`; a [force] scene solves with `NewtonOptions::scenes()` and refuses the table)",
    ),
];

fn spec() -> TissueSpec {
    TissueSpec::default()
}

fn newton() -> NewtonOptions {
    NewtonOptions::source()
}

const BRANCH_KEYS: [(&str, &str, &str, &str, &str); 6] = [
    (
        "k",
        "float",
        "≥ 0; a dashpot takes none",
        "E",
        "stiffness of the branch (required by every law but the dashpot)",
    ),
    (
        "law",
        "string",
        "elastic, active, power, maxwell, dashpot",
        "",
        "the rest-length law (docs/MODEL.md §4)",
    ),
    (
        "gamma",
        "float",
        "≥ 0; active and power only (required there)",
        "1/T",
        "rate of the rest length's evolution γ",
    ),
    (
        "eps_c",
        "float",
        "> −1; active and power only (required there)",
        "",
        "the homeostatic (contractile) strain ε_c the law drives the bar to",
    ),
    (
        "n",
        "float",
        "> 0; power only (required there)",
        "",
        "exponent of the power law",
    ),
    (
        "eta",
        "float",
        "> 0; maxwell and dashpot only (required there)",
        "E·T",
        "viscosity η",
    ),
];

macro_rules! key {
    ($table:expr, $name:expr, $kind:expr, $range:expr, required, $unit:expr, $meaning:expr) => {
        Key {
            table: $table,
            name: $name,
            kind: $kind,
            range: $range,
            default: None,
            unit: $unit,
            meaning: $meaning,
        }
    };
    ($table:expr, $name:expr, $kind:expr, $range:expr, $default:expr, $unit:expr, $meaning:expr) => {
        Key {
            table: $table,
            name: $name,
            kind: $kind,
            range: $range,
            default: Some($default),
            unit: $unit,
            meaning: $meaning,
        }
    };
}

/// Every key, table by table in the order of [`TABLES`].
pub fn keys() -> Vec<Key> {
    let mut keys = vec![
        key!(
            "geometry",
            "grid",
            "integer",
            "≥ 1; not with nodes",
            required,
            "squares",
            "squares of the perturbed grid along x ((grid + 1)(grid_y + 1) nodes); required unless `nodes` is given"
        ),
        key!(
            "geometry",
            "grid_y",
            "integer",
            "≥ 1; not in a wound scene",
            || "grid".into(),
            "squares",
            "squares along y"
        ),
        key!(
            "geometry",
            "grid_z",
            "integer",
            "≥ 1; [force] scenes only",
            || "absent: a planar scene".into(),
            "squares",
            "squares along z: a 3D aggregate (S2) of (grid+1)(grid_y+1)(grid_z+1) nodes"
        ),
        key!(
            "geometry",
            "amplitude",
            "float",
            "[0, 0.5); not with nodes",
            required,
            "ℓ",
            "each node moved by a uniform random offset of at most this, per component; required unless `nodes` is given"
        ),
        key!(
            "geometry",
            "seed",
            "integer",
            "≥ 0; not with nodes",
            required,
            "",
            "seed of the perturbation (`--seed N` sets it); required unless `nodes` is given"
        ),
        key!(
            "geometry",
            "lattice",
            "string",
            "square, hexagonal; [loading] and [wound] scenes",
            || "square".into(),
            "",
            "the unperturbed layout filling grid × grid_y: unit squares, or a hexagonal lattice of unit spacing (rows √3/2 apart: near-regular hexagonal cells)"
        ),
        key!(
            "geometry",
            "nodes",
            "string",
            "a path; [loading] and [wound] scenes in the plane",
            || "absent: a grid".into(),
            "",
            "a CSV file of cell centres, one `x,y` per line (a header line and `#` comments allowed), relative to the scene file; no two equal, not all on one line, each coordinate 0 or of magnitude in [1.8e-43, 3.2e60]; a stretch grips the nodes within half their mean nearest-neighbour distance of the smallest and the largest x"
        ),
        key!(
            "geometry",
            "surface",
            "string",
            "plane, half-cylinder, tilted-plane; [loading] scenes only",
            || "plane".into(),
            "",
            "the surface the sheet lies on: a curved monolayer in space (docs/MODEL.md §13)"
        ),
        key!(
            "geometry",
            "tilt",
            "float",
            "|tilt| ≤ 2π; tilted-plane only (required there)",
            || "absent".into(),
            "rad",
            "angle of the tilted plane about the x axis"
        ),
        key!(
            "tissue",
            "area_penalty",
            "float",
            "≥ 0",
            || spec().area_penalty.to_string(),
            "E/ℓ⁴",
            "λ_A of the cell-area energy ½ λ_A (A − A0)²; 0: no area elements"
        ),
        key!(
            "tissue",
            "xi_penalty",
            "float",
            "≥ 0",
            || spec().xi_penalty.to_string(),
            "E",
            "λ_ξ of the ξ-penalty ½ λ_ξ ‖ξ − ξ_prev‖² of relaxed vertices"
        ),
        key!(
            "tissue",
            "relaxed",
            "string",
            "none, boundary, all",
            || "none".into(),
            "",
            "which vertices may slide inside their triangle (ξ-relaxation, docs/MODEL.md §6)"
        ),
        key!(
            "tissue",
            "tol_r",
            "float",
            "(0, 1)",
            || spec().tol_r.to_string(),
            "",
            "boundary filter: a boundary triangle with normalised quality r/R below this is dropped (docs/MODEL.md §7)"
        ),
        key!(
            "tissue",
            "dt",
            "float",
            "> 0",
            || spec().dt.to_string(),
            "T",
            "the time step Δt of the rest-length laws. Phases are lengths of physical time: `--set tissue.dt=…` keeps every phase's duration (its steps × the scene's Δt; `--set tissue.dt=0.025` on a Δt = 0.05 scene runs twice the steps), an error naming the phase if that is not a whole number of steps (a phase set by --set too is taken as written)"
        ),
        key!(
            "tissue",
            "theta",
            "float",
            "(0, 1]",
            || spec().theta.to_string(),
            "",
            "θ of the θ-scheme (½: second order)"
        ),
        key!(
            "tissue",
            "vertex_prestrain",
            "float",
            "> −1",
            || spec().vertex_prestrain.to_string(),
            "",
            "initial strain of the vertex bars (their rest length is l/(1 + prestrain))"
        ),
        key!(
            "tissue",
            "flip_hysteresis",
            "float",
            "[0, π)",
            || spec().flip_hysteresis.to_string(),
            "rad",
            "a remodelling flip needs the opposite angles' sum to exceed π by this"
        ),
        key!(
            "tissue",
            "remodel_events",
            "string",
            "in-step, per-step",
            || "in-step".into(),
            "",
            "when a remodelled topology changes: in-step, where the motion changes it (the step is split at the event, remodelled there and continued; results converge in Δt), or per-step, once after every step (the source's)"
        ),
        key!(
            "tissue",
            "area_transfer",
            "string",
            "keep-reference, keep-pressure",
            || "keep-reference".into(),
            "",
            "what a cell whose ring changed keeps: its reference area, or its pressure"
        ),
        key!(
            "tissue",
            "xi_bound",
            "bool",
            "true, false",
            || spec().xi_bound.to_string(),
            "",
            "relaxed vertices kept inside their triangles by a stiff one-sided penalty on their barycentric coordinates (docs/MODEL.md §6); false: the source, whose vertices may leave them"
        ),
        key!(
            "tissue",
            "fail_on_inversion",
            "bool",
            "true, false",
            || spec().fail_on_inversion.to_string(),
            "",
            "a step that leaves a nodal triangle inverted or a cell with area ≤ 0 fails the run (its frame written); false: counted in the series and summary, and a warning"
        ),
    ];
    for table in ["tissue.nodal", "tissue.vertex"] {
        keys.extend(
            BRANCH_KEYS
                .iter()
                .map(|&(name, kind, range, unit, meaning)| Key {
                    table,
                    name,
                    kind,
                    range,
                    default: None,
                    unit,
                    meaning,
                }),
        );
    }
    keys.extend([
        key!("loading", "stretch", "float", "> −1", required, "",
            "final extension of the right side, a fraction of the width"),
        key!("loading", "steps", "integer", "≥ 1", required, "steps",
            "load steps to reach it (linear ramp); a phase, kept in time by --set tissue.dt"),
        key!("loading", "hold_steps", "integer", "≥ 0", || "0".into(), "steps",
            "steps held at the final extension; a phase, kept in time by --set tissue.dt"),
        key!("loading", "clamped", "bool", "true, false", || "false".into(), "",
            "true: the whole boundary clamped; false: rollers on the ends"),
        key!("loading", "ends_held", "bool", "true, false", || "false".into(), "",
            "true: both ends held in x and y (the right one moved in x); always so on a surface"),
        key!("loading", "max_cuts", "integer", "0…30", || DEFAULT_MAX_CUTS.to_string(), "",
            "a step Newton cannot solve is halved, at most this many times"),
        key!("loading", "predictor", "bool", "true, false", || "true".into(), "",
            "each step's Newton starts from the equilibria extrapolated along the grips' progress — the quadratic through the last three, or the secant through the last two (across topology changes too; no factorisation; kept when it lowers the energy) — and the first step from the linearised response to the grips' increment (one factorisation); false: from the last equilibrium with only the grips moved"),
        key!("force", "total", "float", "finite", required, "E/ℓ",
            "total end force on the right side (S2: the end face) at the last step"),
        key!("force", "steps", "integer", "≥ 1", required, "steps",
            "steps of the linear force ramp"),
        key!("wound", "contract_steps", "integer", "≥ 0", required, "steps",
            "steps of contraction before the ablation; a phase, kept in time by --set tissue.dt"),
        key!("wound", "ablated_cells", "integer", "≥ 1; one selector", || "one of ablated_cells, cells, polygon, discs".into(), "cells",
            "cells nearest the centre ablated, fewer than the tissue's cells (its interior nodes); exactly one of ablated_cells, cells, polygon, discs chooses them, on the initial node positions (a --set of one replaces the file's)"),
        key!("wound", "centre_x", "float", "finite; with centre_y", || "absent".into(), "ℓ",
            "x of the wound's centre: the ablated cells are those whose nodes lie nearest it (a disc of cells anywhere); absent, the centroid of the nodes"),
        key!("wound", "centre_y", "float", "finite; with centre_x", || "absent".into(), "ℓ",
            "y of the wound's centre (with centre_x)"),
        key!("wound", "cells", "array of integers", "cell ids; one selector", || "absent".into(), "",
            "the cells ablated, by id: a cell's id is its node index, the frames' cell_id (interior nodes only; each once; not every cell)"),
        key!("wound", "polygon", "array of [x, y]", "≥ 3 finite corners; one selector", || "absent".into(), "ℓ",
            "the cells whose nodes lie inside this polygon ablated (corners in order, either orientation; even–odd rule)"),
        key!("wound", "discs", "array of [x, y, cells]", "cells ≥ 1, discs disjoint; one selector", || "absent".into(), "ℓ",
            "several wounds: each disc the `cells` cells whose nodes lie nearest (x, y); two discs may not share a cell"),
        key!("wound", "interior_stiffness", "float", "≥ 0", required, "",
            "factor on the stiffness of the bars inside the wound"),
        key!("wound", "ring_delay", "integer", "≥ 0", required, "steps",
            "steps after the ablation before the wound ring contracts; a phase, kept in time by --set tissue.dt"),
        key!("wound", "ring_factor", "float", "> 0; or ring_schedule", || "one of ring_factor, ring_schedule".into(), "",
            "factor on the wound-ring vertex bars' ε_c, from the ring phase (ring_delay steps after the ablation) on"),
        key!("wound", "ring_schedule", "array of [t, factor]", "times non-decreasing, factors > 0; or ring_factor", || "absent: [[0, 1], [T, 1], [T, ring_factor]], T the ring phase's start".into(), "T",
            "the ring factor as a function of time t (the series' time): piecewise linear through the points, constant beyond them, two points at one time a jump; each step takes the factor at its end; it acts from the ablation on (ring_delay still marks the series' ring phase); a --set of it replaces the file's ring_factor"),
        key!("wound", "heal_steps", "integer", "≥ 0", required, "steps",
            "steps after the ring contracts; a phase, kept in time by --set tissue.dt"),
        key!("wound", "clamped_rows", "integer", "0, 1, 2, 3", || "1".into(), "rows",
            "rows of nodes clamped from the outer boundary: 0, a free boundary (the rigid modes held by a support that carries no force: the node of least x in x and y, that of largest x in y); 1, the boundary nodes (the source); 2, also the outermost cells, which anchors the vertex network (docs/STABILITY.md, inverted triangles)"),
        key!("remodel", "policy", "string", "refresh, keep, ltensor", required, "",
            "rest lengths of new bars: stress-free (refresh), the old L_0 (keep), fitted to the cell's L-tensor (ltensor) (docs/MODEL.md §8)"),
        key!("remodel", "map", "string", "none, full, split, split-balanced, source-full, source-split", required, "",
            "the Equilibrium-Preserving Map after a topology change (docs/MODEL.md §8); extension scenes: none"),
        key!("remodel", "regularisation", "string", "none, l-curve, discrepancy; consistent maps only", || "none".into(), "",
            "how the map treats forces its bars cannot carry (near-mechanisms, infeasible maps): none, the minimum-norm correction; l-curve or discrepancy, a Tikhonov correction whose weight is chosen at the L-curve's corner or by the discrepancy principle (docs/STABILITY.md, the map's regularisation)"),
        key!("remodel", "discrepancy", "float", "> 1; with regularisation = discrepancy", || format!("{}", super::convert::DEFAULT_DISCREPANCY), "",
            "the discrepancy principle's factor τ: the map may leave τ times the force imbalance that no rest lengths of the new bars can remove"),
        key!("remodel", "prior", "string", "forces, rest-lengths; with a regularisation", || "forces".into(), "",
            "what a change of the regularised map costs: every bar's force change alike (forces, the minimum-norm map's measure), or the change of the rest lengths weighted by the bars' axial stiffness (rest-lengths)"),
        key!("remodel", "map_scope", "string", "global, local; with a map", || "global".into(), "",
            "which bars the map changes: every bar (global), or those within map_rings rings of the changed ones, the others held at their transferred rest lengths (local; issue #38)"),
        key!("remodel", "map_rings", "integer", "≥ 1; with map_scope = local", || format!("{}", crate::remodel::MapScope::DEFAULT_RINGS), "rings",
            "rings of bars around the changes a local map starts from (doubled while its bars cannot match the target)"),
        key!("newton", "criterion", "string", "both, residual, step", || "both".into(), "",
            "which tests must hold for convergence"),
        key!("newton", "residual_tol", "float", "> 0",
            || newton().tolerances.residual.map_or("1e-10".into(), |r| format!("{r:e}")), "",
            "‖g‖ ≤ residual_tol · force scale"),
        key!("newton", "step_tol", "float", "> 0",
            || newton().tolerances.step.map_or("1e-10".into(), |r| format!("{r:e}")), "",
            "the last step ‖δ‖ ≤ step_tol · length_scale"),
        key!("newton", "force_scale", "float", "> 0; not with relative = true", || "1.0".into(), "E/ℓ",
            "the fixed force scale of the residual test, ‖g‖ ≤ residual_tol · force_scale: 1 (the source's unit stiffness) in every built-in scene; a scene with every stiffness × c sets c and keeps every Newton iteration (docs/STABILITY.md)"),
        key!("newton", "relative", "bool", "true, false", || "false (true with geometry.nodes)".into(), "",
            "true: the force scale is the gross force ‖Σ|g_e|‖ of the state (the default for a file of centres, whose unit is its own, unless force_scale is given)"),
        key!("newton", "length_scale", "float", "> 0", || newton().tolerances.length_scale.to_string(), "ℓ",
            "the length scale of the step test"),
        key!("newton", "max_iterations", "integer", "≥ 1", || newton().max_iterations.to_string(), "",
            "iterations before a step is declared not converged (and cut)"),
        key!("newton", "line_search", "bool", "true, false", || newton().line_search.is_some().to_string(), "",
            "backtracking Armijo line search"),
        key!("newton", "armijo", "float", "(0, 1)", || format!("{:e}", Armijo::default().c), "",
            "Armijo's sufficient-decrease constant"),
        key!("newton", "min_step", "float", "(0, 1]", || format!("{:e}", Armijo::default().min_step), "",
            "the smallest step length the line search tries"),
        key!("newton", "keep_factorization", "float", "(0, 1)", || "absent: full Newton".into(), "",
            "modified Newton: the factorisation is kept while ‖g‖ contracts by this factor (the built-in scenes: 0.5)"),
        key!("newton", "keep_factorization_from", "integer", "≥ 0", || "0".into(), "unknowns",
            "modified Newton only from this many unknowns, full Newton below (the built-in scenes: 5000, docs/BENCHMARKS.md §11); 0: at every size"),
        key!("newton", "trust_region", "bool", "true, false", || "false".into(), "",
            "a trust region instead of the line search: steps (K + μI) p = −g with μ driven by the ratio of actual to predicted decrease, measured against tr K / n (rotation- and stiffness-scale-invariant), saddles left along negative curvature; for mechanisms and buckling (the line search leaves only a start in the hard case, such as S5's flat sheet on a tilted plane, along negative curvature; the line search and keep_factorization are then unused)"),
    ]);
    // the keys of the kinds registered in this process
    for kind in crate::scenes::kind::registered() {
        keys.extend(kind.keys().iter().map(|k| Key {
            table: kind.table(),
            name: k.name,
            kind: k.kind,
            range: k.range,
            default: k.default,
            unit: k.unit,
            meaning: k.meaning,
        }));
    }
    keys
}

/// docs/SCENES.md: every table and key, generated from [`keys`].
pub fn markdown() -> String {
    let keys = keys();
    let mut out = String::from(
        "# Scene files\n\n\
         Generated by `monolayer keys` from the code (`src/scene_file/keys.rs`); a test fails \
         when this file is stale. `monolayer template SCENE` prints a built-in scene as a \
         commented file to start from; `--set table.key=value` (repeatable) and `--seed N` \
         override keys on `run` and `validate` (`--set tissue.nodal[0].k=0.5` for a branch).\n\n\
         A scene has one of the tables `[loading]`, `[force]`, `[wound]`; only what the file \
         names is simulated (no `[[tissue.vertex]]`: no vertex bars; `area_penalty = 0`: no area \
         elements).\n\n",
    );
    out += &format!("**Units.** {UNITS}\n");
    let registered = crate::scenes::kind::registered();
    let theirs = registered.iter().map(|k| (k.table(), k.what()));
    for (table, what) in TABLES.iter().copied().chain(theirs) {
        out += &format!("\n## [{table}]\n\n{what}.\n\n");
        out += "| key | type | values | default | unit | meaning |\n|---|---|---|---|---|---|\n";
        for k in keys.iter().filter(|k| k.table == table) {
            out += &format!(
                "| `{}` | {} | {} | {} | {} | {} |\n",
                k.name,
                k.kind,
                k.range,
                k.default
                    .map_or("required".into(), |d| format!("`{}`", d())),
                if k.unit.is_empty() { "—" } else { k.unit },
                k.meaning
            );
        }
    }
    out
}

/// The key `name` of `table`.
pub(super) fn find(keys: &[Key], table: &str, name: &str) -> Option<usize> {
    keys.iter().position(|k| k.table == table && k.name == name)
}
