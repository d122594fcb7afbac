//! The columns of `series.csv`: a scene's step record as a row
//! ([`SeriesRow`]) and the documentation of every column.

use crate::scenes::aggregate::AggregateStep;
use crate::scenes::extension::ExtensionStep;
use crate::scenes::stretch::StretchStep;
use crate::scenes::wound::WoundStep;
use crate::tissue::Energies;

/// A scene's row as a line of `series.csv`: its columns (required, then
/// optional), its values in that order, and the energies of the model's
/// other sets (a user's own elements), written as `energy_<set>` columns
/// between the two.
pub(super) trait SeriesRow {
    /// Columns that hold a finite value in every row.
    fn required(&self) -> &[&'static str];
    /// Columns that may be empty.
    fn optional(&self) -> &[&'static str] {
        &[]
    }
    /// The values, required then optional.
    fn values(&self) -> Vec<Option<f64>>;
    /// The row's energies, if the scene records them.
    fn energies(&self) -> Option<&Energies> {
        None
    }
    /// Step number (1-based).
    fn step(&self) -> usize;
    /// Its Newton iterations.
    fn iterations(&self) -> usize;
    /// The frame's time (or load parameter).
    fn time(&self) -> f64;
}

/// Every column a scene's `series.csv` may have: name, unit (see
/// [`crate::scene_file::keys::UNITS`]; `—` for a pure number), meaning.
/// `monolayer columns` prints it; docs/USER_GUIDE.md's table is that text (a test
/// checks both, and that every column a scene writes is here).
pub const COLUMN_DOCS: &[(&str, &str, &str)] = &[
    ("step", "—", "step number, 1-based (integer)"),
    ("time", "T", "time at the end of the step, `step · Δt`"),
    (
        "phase",
        "—",
        "wound scenes: `contraction` (before the ablation), `wounded`, `ring` (the wound ring contracting)",
    ),
    (
        "u_x",
        "ℓ",
        "stretch scenes: the prescribed extension of the right side",
    ),
    (
        "reaction",
        "E/ℓ",
        "the total reaction `R_x` on the pulled side (extension scenes: on the clamped side)",
    ),
    (
        "force",
        "E/ℓ",
        "extension scenes: the total applied end force",
    ),
    (
        "displacement",
        "ℓ",
        "extension scenes: the mean `x` displacement of the loaded side (face)",
    ),
    (
        "wound_area",
        "ℓ²",
        "wound scenes: the area of the ablated cells (0 before the ablation)",
    ),
    (
        "wound_ratio",
        "—",
        "wound scenes: `r_A = A_wound / A_wound(t_ablation)` (empty before the ablation)",
    ),
    (
        "ring_tension",
        "E/ℓ",
        "wound scenes: the mean tension of the wound-ring vertex bars (0 before the ablation)",
    ),
    (
        "energy_nodal",
        "E",
        "energy of the nodal bars at the converged state",
    ),
    ("energy_vertex", "E", "energy of the vertex bars"),
    ("energy_area", "E", "energy of the cell-area penalties"),
    (
        "energy_xi",
        "E",
        "energy of the ξ-penalties of relaxed vertices",
    ),
    (
        "energy_*",
        "E",
        "the energy of an element set a user's hooks added (its name, spaces as `_`)",
    ),
    (
        "newton_iterations",
        "—",
        "Newton iterations of the step (summed over its sub-steps if it was cut)",
    ),
    (
        "factorizations",
        "—",
        "numeric factorisations of the tangent attempted in the step: a failed sub-step's, an indefinite tangent's shifted retries and the first step's predictor (`loading.predictor`) included; fewer than the iterations where a factorisation is kept (`newton.keep_factorization`)",
    ),
    (
        "e_nodal",
        "—",
        "`E_D`, the equilibrium measure of the nodal network: the mean over nodes of `‖Σ_j t_ij‖ / Σ_j ‖t_ij‖` (0: every node balanced by its nodal bars alone)",
    ),
    (
        "e_vertex",
        "—",
        "`E_V`, the same over vertices and their vertex-bar tractions (0: a pure vertex-model equilibrium)",
    ),
    (
        "max_area_change",
        "—",
        "the largest relative cell-area change `|A/A0 − 1|`",
    ),
    (
        "mean_area_change",
        "—",
        "the mean relative cell-area change `|A/A0 − 1|`",
    ),
    (
        "nodal_events",
        "—",
        "nodal bars born + died in the remodelling after the step",
    ),
    (
        "vertex_events",
        "—",
        "vertex bars born + died in the remodelling after the step",
    ),
    (
        "remodelling_events",
        "—",
        "wound scenes: bars born + died in the remodelling after the step",
    ),
    (
        "nodal_born_axial",
        "—",
        "of the nodal bars born, those along the stretch axis `x` in the initial configuration (`|Δx| ≥ |Δ⊥|`)",
    ),
    (
        "nodal_born_transversal",
        "—",
        "of the nodal bars born, those across it (on a cylinder: circumferential)",
    ),
    (
        "cuts",
        "—",
        "how many times a failed (sub-)step was halved (0: it converged at once)",
    ),
    ("bars", "—", "3D aggregates: the bars after the step"),
    (
        "attaching_tets",
        "—",
        "3D aggregates: tetrahedra of the step's tetrahedralisation the sliver filter kept to attach a node it would have cut off (each such node's best-shaped Delaunay tetrahedron)",
    ),
    (
        "map_error_before",
        "—",
        "the Equilibrium-Preserving Map's relative force error `‖g − r‖ / max(‖r‖, 1)` on the new topology before mapping (empty: no map ran)",
    ),
    ("map_error_after", "—", "the same after mapping"),
    (
        "map_weight",
        "—",
        "the regularised map's relative Tikhonov weight `a` its criterion chose (largest over a split map's problems; empty: no regularised map ran)",
    ),
    (
        "min_barycentric",
        "—",
        "the smallest barycentric coordinate of a relaxed vertex in its triangle (negative: one left it; empty: none relaxed)",
    ),
    (
        "inverted_triangles",
        "—",
        "nodal triangles inverted (or degenerate) in the plane (empty on a surface)",
    ),
    (
        "nonpositive_cells",
        "—",
        "cells with area ≤ 0 (turned inside out) in the plane (empty on a surface)",
    ),
];

/// [`COLUMN_DOCS`] as a Markdown table.
pub fn columns_markdown() -> String {
    let mut out = String::from("| column | unit | meaning |\n|---|---|---|\n");
    for (name, unit, meaning) in COLUMN_DOCS {
        out += &format!("| `{name}` | {unit} | {meaning} |\n");
    }
    out
}

/// The columns of `series.csv` that count (steps, iterations, events):
/// written as integers.
pub(super) const COUNT_COLUMNS: &[&str] = &[
    "step",
    "newton_iterations",
    "factorizations",
    "nodal_events",
    "vertex_events",
    "remodelling_events",
    "nodal_born_axial",
    "nodal_born_transversal",
    "cuts",
    "bars",
    "attaching_tets",
    "inverted_triangles",
    "nonpositive_cells",
];

/// The column of a set's energy: `energy_` and its name, spaces as
/// underscores.
pub(super) fn energy_column(set: &str) -> String {
    format!("energy_{}", set.replace(' ', "_"))
}

impl SeriesRow for StretchStep {
    fn required(&self) -> &[&'static str] {
        &[
            "step",
            "time",
            "u_x",
            "reaction",
            "energy_nodal",
            "energy_vertex",
            "energy_area",
            "energy_xi",
            "newton_iterations",
            "factorizations",
            "e_nodal",
            "e_vertex",
            "max_area_change",
            "mean_area_change",
            "nodal_events",
            "vertex_events",
            "nodal_born_axial",
            "nodal_born_transversal",
            "cuts",
        ]
    }
    fn optional(&self) -> &[&'static str] {
        &[
            "map_error_before",
            "map_error_after",
            "map_weight",
            "min_barycentric",
            "inverted_triangles",
            "nonpositive_cells",
        ]
    }

    fn values(&self) -> Vec<Option<f64>> {
        let e = &self.energies;
        let mut v: Vec<Option<f64>> = [
            self.step as f64,
            self.time,
            self.u_x,
            self.reaction,
            e.nodal,
            e.vertex,
            e.area,
            e.xi,
            self.iterations as f64,
            self.factorizations as f64,
            self.e_nodal,
            self.e_vertex,
            self.max_area_change,
            self.mean_area_change,
            self.nodal_events as f64,
            self.vertex_events as f64,
            self.born_axial as f64,
            self.born_transversal as f64,
            f64::from(self.cuts),
        ]
        .into_iter()
        .map(Some)
        .collect();
        v.push(self.map.as_ref().map(|m| m.error_before));
        v.push(self.map.as_ref().map(|m| m.error_after));
        v.push(self.map.as_ref().and_then(|m| m.weight));
        v.push(self.min_barycentric);
        v.push(self.inverted_triangles.map(|n| n as f64));
        v.push(self.nonpositive_cells.map(|n| n as f64));
        v
    }

    fn energies(&self) -> Option<&Energies> {
        Some(&self.energies)
    }

    fn step(&self) -> usize {
        self.step
    }

    fn iterations(&self) -> usize {
        self.iterations
    }

    fn time(&self) -> f64 {
        self.time
    }
}

impl SeriesRow for WoundStep {
    fn required(&self) -> &[&'static str] {
        &[
            "step",
            "time",
            "phase",
            "wound_area",
            "ring_tension",
            "energy_nodal",
            "energy_vertex",
            "energy_area",
            "energy_xi",
            "newton_iterations",
            "factorizations",
            "e_nodal",
            "e_vertex",
            "remodelling_events",
            "inverted_triangles",
            "nonpositive_cells",
        ]
    }
    fn optional(&self) -> &[&'static str] {
        &[
            "wound_ratio",
            "map_error_before",
            "map_error_after",
            "map_weight",
            "min_barycentric",
        ]
    }

    fn values(&self) -> Vec<Option<f64>> {
        let e = &self.energies;
        let mut v: Vec<Option<f64>> = [
            self.step as f64,
            self.time,
            f64::from(self.phase),
            self.wound_area,
            self.ring_tension,
            e.nodal,
            e.vertex,
            e.area,
            e.xi,
            self.iterations as f64,
            self.factorizations as f64,
            self.e_nodal,
            self.e_vertex,
            self.events as f64,
            self.inverted_triangles as f64,
            self.nonpositive_cells as f64,
        ]
        .into_iter()
        .map(Some)
        .collect();
        // no wound before ablation: empty cells, not NaN
        v.push(self.wound_ratio.is_finite().then_some(self.wound_ratio));
        v.push(self.map.as_ref().map(|m| m.error_before));
        v.push(self.map.as_ref().map(|m| m.error_after));
        v.push(self.map.as_ref().and_then(|m| m.weight));
        v.push(self.min_barycentric);
        v
    }

    fn energies(&self) -> Option<&Energies> {
        Some(&self.energies)
    }

    fn step(&self) -> usize {
        self.step
    }

    fn iterations(&self) -> usize {
        self.iterations
    }

    fn time(&self) -> f64 {
        self.time
    }
}

impl SeriesRow for ExtensionStep {
    fn required(&self) -> &[&'static str] {
        &[
            "step",
            "force",
            "displacement",
            "nodal_events",
            "newton_iterations",
            "factorizations",
        ]
    }

    fn values(&self) -> Vec<Option<f64>> {
        [
            self.step as f64,
            self.force,
            self.displacement,
            self.events as f64,
            self.iterations as f64,
            self.factorizations as f64,
        ]
        .into_iter()
        .map(Some)
        .collect()
    }

    fn step(&self) -> usize {
        self.step
    }

    fn iterations(&self) -> usize {
        self.iterations
    }

    /// The frames of S1 are timed by the force.
    fn time(&self) -> f64 {
        self.force
    }
}

impl SeriesRow for AggregateStep {
    fn required(&self) -> &[&'static str] {
        &[
            "step",
            "force",
            "displacement",
            "reaction",
            "nodal_events",
            "bars",
            "attaching_tets",
            "newton_iterations",
            "factorizations",
        ]
    }

    fn values(&self) -> Vec<Option<f64>> {
        [
            self.step as f64,
            self.force,
            self.displacement,
            self.reaction,
            self.events as f64,
            self.bars as f64,
            self.attaching as f64,
            self.iterations as f64,
            self.factorizations as f64,
        ]
        .into_iter()
        .map(Some)
        .collect()
    }

    fn step(&self) -> usize {
        self.step
    }

    fn iterations(&self) -> usize {
        self.iterations
    }

    /// The frames of S2 are timed by the force.
    fn time(&self) -> f64 {
        self.force
    }
}

/// A row of a kind outside the library ([`crate::scenes::kind::Row`]) with
/// its columns: `step`, the kind's, `newton_iterations`, `factorizations`.
pub(super) struct KindRow<'a> {
    pub(super) row: &'a crate::scenes::kind::Row,
    pub(super) columns: &'a [&'static str],
}

impl SeriesRow for KindRow<'_> {
    fn required(&self) -> &[&'static str] {
        self.columns
    }

    fn values(&self) -> Vec<Option<f64>> {
        let r = self.row;
        std::iter::once(r.step as f64)
            .chain(r.values.iter().copied())
            .chain([r.iterations as f64, r.factorizations as f64])
            .map(Some)
            .collect()
    }

    fn step(&self) -> usize {
        self.row.step
    }

    fn iterations(&self) -> usize {
        self.row.iterations
    }

    fn time(&self) -> f64 {
        self.row.time
    }
}
