//! Time to equilibrium: what a user waits for, measured on a problem where
//! a first-order method is the natural competitor. A pre-stressed planar
//! vertex model — vertex springs `½ k (ℓ − ℓ0)²` (`k = 1`, `ℓ0 = 1/√3`,
//! the side of the unit hexagon) and area elasticity `½ K_A (A − A0)²`
//! (`K_A = 1`, `A0 = 1.3 · √3/2`: every cell wants 30 % more area than it
//! has) on a hexagonal sheet whose vertices are perturbed by `N(0, 0.05²)`,
//! rigid motions pinned — built from the library's own elements
//! ([`NodalBar`] on vertex nodes, [`CellArea::polygon`]), is solved from
//! the same start by our Newton and by an L-BFGS (argmin's, memory 10,
//! Moré–Thuente line search) on the same energy and exact gradient, run in
//! the same process, both stopped at the same gradient criterion and
//! checked to reach the same energy. Each size runs in a child process
//! (`monolayer bench --equilibrium-size SIDE`, hidden) so that the peak
//! memory is that size's own.

use super::driver::{Tangent, TimedSystem, peak_memory, reset_peak_memory};
use argmin::core::{CostFunction, Error as ArgminError, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use monolayer::assembly::Assembler;
use monolayer::dofs::{Constraints, DofMap};
use monolayer::model::{ConnectivityError, ElementSet, Model};
use monolayer::solver::{LinearOptions, NewtonOptions, Problem};
use monolayer::system::ModelProblem;
use monolayer_elements::law::Elastic;
use monolayer_elements::{CellArea, EvalPath, NodalBar};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::cell::{Cell, RefCell};
use std::collections::{BTreeSet, HashMap};
use std::time::Instant;

/// The spring constant `k` of the vertex springs.
pub const SPRING: f64 = 1.0;
/// The area modulus `K_A`.
pub const AREA_MODULUS: f64 = 1.0;
/// The preferred area over the hexagon's (`A0 = 1.3 · √3/2`).
pub const AREA_EXCESS: f64 = 1.3;
/// The standard deviation of the vertices' perturbation.
pub const NOISE: f64 = 0.05;
/// The gradient criterion both solvers stop at: `‖g‖₂ ≤ 10⁻⁸ ·
/// ‖Σ_e |g_e|‖₂`, the gross force measured once, at the start (the same
/// absolute number for both). Not the library's default `10⁻¹⁰`: L-BFGS's
/// line search compares energies, and below `‖g‖ ≈ 10⁻⁹` of the gross
/// force the energy changes it would need to see are under the energy's
/// round-off (measured: it stalls at 2–3·10⁻⁹ and its line search fails),
/// where Newton, which solves on the gradient, goes on to 10⁻¹⁰ in one more
/// iteration.
pub const RELATIVE_TOLERANCE: f64 = 1e-8;
/// The contraction of the modified-Newton row
/// ([`NewtonOptions::keep_factorization`]): the built-in scenes'.
pub use monolayer::solver::MODIFIED_CONTRACTION;
/// L-BFGS gives up after this many iterations.
pub const LBFGS_MAX_ITERATIONS: u64 = 200_000;
/// … or after this many times the faster Newton's time (setup included),
/// but not before [`LBFGS_MIN_SECONDS`]: the ratio is then a lower bound,
/// and the table says so.
pub const LBFGS_BUDGET: f64 = 30.0;
/// The least time L-BFGS is given (s).
pub const LBFGS_MIN_SECONDS: f64 = 2.0;

/// The vertex model of a `side × side` hexagonal sheet.
pub struct VertexSheet {
    /// Springs on the cell edges, then the cells' area penalties.
    pub model: Model,
    /// The perturbed start.
    pub u: Vec<f64>,
    /// One vertex fixed, a second one's `y` (the rigid motions).
    pub constraints: Constraints,
    /// Cells.
    pub cells: usize,
}

/// `side × side` hexagonal cells (a triangular lattice of unit spacing, odd
/// rows shifted by ½, each point's Voronoi hexagon), the shared vertices
/// perturbed by `N(0, NOISE²)` from `seed`.
pub fn vertex_sheet(side: usize, seed: u64) -> Result<VertexSheet, ConnectivityError> {
    let r = 1.0 / 3f64.sqrt();
    let mut index: HashMap<(i64, i64), usize> = HashMap::new();
    let mut points: Vec<[f64; 2]> = Vec::new();
    let mut rings: Vec<[usize; 6]> = Vec::with_capacity(side * side);
    for j in 0..side {
        for i in 0..side {
            let c = [
                i as f64 + 0.5 * (j % 2) as f64,
                j as f64 * 3f64.sqrt() / 2.0,
            ];
            let mut ring = [0usize; 6];
            for (k, slot) in ring.iter_mut().enumerate() {
                let a = std::f64::consts::FRAC_PI_6 + k as f64 * std::f64::consts::FRAC_PI_3;
                let p = [c[0] + r * a.cos(), c[1] + r * a.sin()];
                let key = ((p[0] * 1e6).round() as i64, (p[1] * 1e6).round() as i64);
                *slot = *index.entry(key).or_insert_with(|| {
                    points.push(p);
                    points.len() - 1
                });
            }
            rings.push(ring);
        }
    }
    // N(0, σ²) by Box–Muller
    let mut rng = StdRng::seed_from_u64(seed);
    let mut normal = move || {
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(f64::MIN_POSITIVE), rng.random());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    for p in &mut points {
        p[0] += NOISE * normal();
        p[1] += NOISE * normal();
    }
    let dofs = DofMap::planar(points.len());
    let u = dofs.state(&points, 0.0);
    let edges: BTreeSet<(usize, usize)> = rings
        .iter()
        .flat_map(|ring| (0..6).map(move |k| (ring[k], ring[(k + 1) % 6])))
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    let mut springs = ElementSet::on("vertex springs", &dofs);
    for &(a, b) in &edges {
        springs.push_nodes(
            NodalBar::new(Elastic::spring(SPRING, r)),
            &dofs,
            &[a, b],
            &[],
        )?;
    }
    let area0 = AREA_EXCESS * 3f64.sqrt() / 2.0;
    let mut areas = ElementSet::on("cell areas", &dofs);
    for ring in &rings {
        areas.push_nodes(CellArea::polygon(6, AREA_MODULUS, area0), &dofs, ring, &[])?;
    }
    let mut model = Model::new(dofs);
    model.add(springs)?;
    model.add(areas)?;
    // the rigid motions: the first vertex fixed, and the `y` of the vertex
    // farthest from it along x
    let far = (0..points.len())
        .max_by(|&a, &b| points[a][0].total_cmp(&points[b][0]))
        .unwrap_or(0);
    let mut constraints = dofs.constraints();
    constraints.fix_node(0);
    constraints.fix_component(far, 1);
    Ok(VertexSheet {
        model,
        u,
        constraints,
        cells: rings.len(),
    })
}

/// One size of the time-to-equilibrium table.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct EquilibriumRow {
    /// Hexagons per side.
    pub side: usize,
    /// Cells.
    pub cells: usize,
    /// Free DOFs.
    pub dofs: usize,
    /// The gradient criterion both met (`‖g‖₂`).
    pub tolerance: f64,
    /// Pattern, ordering and symbolic analysis (s).
    pub setup: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// Numeric factorisations attempted (shifted retries included).
    pub attempts: usize,
    /// Iterations whose tangent needed a diagonal shift.
    pub shifted: usize,
    /// Iterations whose step the line search cut.
    pub cuts: usize,
    /// Newton's wall time (s), setup excluded.
    pub newton: f64,
    /// Of which residual + tangent assembly (s).
    pub assembly: f64,
    /// Of which numeric factorisations (s).
    pub factor: f64,
    /// Of which triangular solves (s).
    pub solve: f64,
    /// Of which line-search evaluations (s).
    pub line_search: f64,
    /// Energy Newton reached.
    pub energy: f64,
    /// `‖g‖₂` Newton reached.
    pub residual: f64,
    /// Peak resident memory of the Newton solve (bytes; 0 if unknown).
    pub newton_peak: f64,
    /// Modified Newton (a factorisation kept while `‖g‖` contracts by
    /// [`MODIFIED_CONTRACTION`]) from the same start: wall time (s),
    /// setup excluded.
    pub modified: f64,
    /// Its iterations.
    pub modified_iterations: usize,
    /// Its numeric factorisations attempted.
    pub modified_attempts: usize,
    /// The energy it reached.
    pub modified_energy: f64,
    /// L-BFGS iterations.
    pub lbfgs_iterations: u64,
    /// L-BFGS energy + gradient evaluations.
    pub lbfgs_evaluations: usize,
    /// L-BFGS wall time (s).
    pub lbfgs: f64,
    /// Energy L-BFGS reached.
    pub lbfgs_energy: f64,
    /// `‖g‖₂` L-BFGS reached.
    pub lbfgs_residual: f64,
    /// Whether L-BFGS met the criterion (else: why it stopped).
    pub lbfgs_stop: String,
    /// Peak resident memory of the L-BFGS solve (bytes; 0 if unknown).
    pub lbfgs_peak: f64,
}

impl EquilibriumRow {
    /// Newton's time to equilibrium over one numeric factorisation's (the
    /// mean of the attempts): how many factorisations' worth the whole
    /// solve costs.
    pub fn factorisations_worth(&self) -> f64 {
        self.newton / (self.factor / self.attempts.max(1) as f64)
    }

    /// The largest of `|W_Newton − W_L-BFGS|` and `|W_Newton −
    /// W_modified|` over `|W_Newton|`.
    pub fn energy_difference(&self) -> f64 {
        let d = |w: f64| (self.energy - w).abs() / self.energy.abs();
        d(self.lbfgs_energy).max(d(self.modified_energy))
    }
}

/// The energy and exact gradient of a model on its free DOFs, for argmin:
/// one assembly gives both, and the last one is kept (the line search asks
/// for the cost and then the gradient at the same point).
struct FirstOrder<'a> {
    inner: RefCell<ModelProblem<'a>>,
    last: RefCell<Option<Evaluated>>,
    evaluations: &'a Cell<usize>,
    /// Evaluations stop (an error ends the run) once this is past.
    deadline: Instant,
}

/// A point, its energy and its gradient.
type Evaluated = (Vec<f64>, f64, Vec<f64>);

/// What the evaluation says when the time budget is spent.
const OUT_OF_TIME: &str = "time budget spent";

impl FirstOrder<'_> {
    fn evaluate(&self, x: &[f64]) -> Result<(f64, Vec<f64>), ArgminError> {
        if let Some((at, w, g)) = self.last.borrow().as_ref()
            && at.as_slice() == x
        {
            return Ok((*w, g.clone()));
        }
        if Instant::now() > self.deadline {
            return Err(ArgminError::msg(OUT_OF_TIME));
        }
        let mut g = vec![0.0; x.len()];
        let w = self.inner.borrow_mut().residual(x, &mut g);
        self.evaluations.set(self.evaluations.get() + 1);
        if !w.is_finite() || g.iter().any(|v| !v.is_finite()) {
            return Err(ArgminError::msg("non-finite energy or gradient"));
        }
        *self.last.borrow_mut() = Some((x.to_vec(), w, g.clone()));
        Ok((w, g))
    }
}

impl CostFunction for FirstOrder<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, ArgminError> {
        self.evaluate(x).map(|(w, _)| w)
    }
}

impl Gradient for FirstOrder<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, x: &Vec<f64>) -> Result<Vec<f64>, ArgminError> {
        self.evaluate(x).map(|(_, g)| g)
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves the sheet of `side × side` cells by Newton (the library's
/// defaults), by modified Newton and by L-BFGS from the same start, in this
/// process; `newton_only`: by Newton alone (a size where L-BFGS would take
/// hours), the other columns left empty.
pub fn equilibrium_row(
    side: usize,
    newton: &NewtonOptions,
    linear: LinearOptions,
    newton_only: bool,
) -> Result<EquilibriumRow, String> {
    let sheet = vertex_sheet(side, 1).map_err(|e| e.to_string())?;
    let start = sheet.u.clone();
    let (cells, constraints) = (sheet.cells, sheet.constraints.clone());
    // the criterion: relative to the gross force at the start, as both
    // solvers see it there
    let (x0, tolerance) = {
        let assembler = Assembler::new(&sheet.model, &constraints).map_err(|e| e.to_string())?;
        let free = assembler.free();
        let mut x0 = vec![0.0; free.len()];
        free.gather(&start, &mut x0);
        let mut probe = ModelProblem::new(&sheet.model, &assembler, &start);
        let mut g = vec![0.0; x0.len()];
        let mut values = vec![0.0; assembler.pattern().row_idx().len()];
        probe.residual_tangent(&x0, &mut g, &mut values);
        (x0, RELATIVE_TOLERANCE * probe.force_scale().unwrap_or(1.0))
    };
    let mut options = newton.clone();
    options.tolerances.residual = Some(tolerance);
    options.tolerances.force_scale = monolayer::solver::ForceScale::Fixed(1.0);

    // Newton
    reset_peak_memory();
    let t = Instant::now();
    let mut timed = TimedSystem::new(sheet.model, &constraints, linear)?;
    let setup = t.elapsed().as_secs_f64();
    let mut u = start.clone();
    let solved = timed
        .solve(&mut u, &options, Tangent::Elements(EvalPath::Fast))
        .map_err(|e| format!("Newton: {e}"))?;
    let newton_peak = peak_memory().unwrap_or(0.0);
    let newton_row = EquilibriumRow {
        side,
        cells,
        dofs: x0.len(),
        tolerance,
        setup,
        iterations: solved.report.iterations,
        attempts: solved.linear.factorizations,
        shifted: solved.report.shifted_iterations,
        cuts: solved.report.cut_iterations,
        newton: solved.seconds,
        assembly: solved.split.assembly,
        factor: solved.linear.factor_seconds,
        solve: solved.linear.solve_seconds,
        line_search: solved.split.line_search,
        energy: solved.report.energy,
        residual: solved.report.residual_norm,
        newton_peak,
        lbfgs_stop: "not run".to_string(),
        ..EquilibriumRow::default()
    };
    if newton_only {
        return Ok(newton_row);
    }
    // modified Newton, from the same start on the same analysis
    let mut u = start.clone();
    let modified = timed
        .solve(
            &mut u,
            &NewtonOptions {
                keep_factorization: Some(MODIFIED_CONTRACTION),
                ..options.clone()
            },
            Tangent::Elements(EvalPath::Fast),
        )
        .map_err(|e| format!("modified Newton: {e}"))?;
    drop(timed);
    // the same sheet again (a model is not cloned)
    let sheet = vertex_sheet(side, 1).map_err(|e| e.to_string())?;

    // L-BFGS on the same energy, from the same start
    let assembler = Assembler::new(&sheet.model, &constraints).map_err(|e| e.to_string())?;
    reset_peak_memory();
    let evaluations = Cell::new(0);
    let problem = FirstOrder {
        inner: RefCell::new(ModelProblem::new(&sheet.model, &assembler, &start)),
        last: RefCell::new(None),
        evaluations: &evaluations,
        deadline: Instant::now()
            + std::time::Duration::from_secs_f64(
                (LBFGS_BUDGET * (setup + solved.seconds.min(modified.seconds)))
                    .max(LBFGS_MIN_SECONDS),
            ),
    };
    let t = Instant::now();
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), 10)
        .with_tolerance_grad(tolerance)
        .and_then(|s| s.with_tolerance_cost(0.0))
        .map_err(|e| e.to_string())?;
    let result = Executor::new(problem, solver)
        .configure(|s| s.param(x0).max_iters(LBFGS_MAX_ITERATIONS))
        .timer(false)
        .run()
        .map_err(|e| format!("L-BFGS: {e}"))?;
    let state = result.state();
    let (lbfgs_iterations, status) = (state.get_iter(), state.get_termination_status().to_string());
    let lbfgs = t.elapsed().as_secs_f64();
    let lbfgs_peak = peak_memory().unwrap_or(0.0);
    let best = state.get_best_param().ok_or("L-BFGS: no iterate")?;
    let mut g = vec![0.0; best.len()];
    let lbfgs_energy = ModelProblem::new(&sheet.model, &assembler, &start).residual(best, &mut g);
    let lbfgs_residual = norm(&g);
    let lbfgs_stop = if lbfgs_residual <= tolerance {
        "converged".to_string()
    } else if status.contains(OUT_OF_TIME) {
        format!("out of time ({LBFGS_BUDGET}× Newton's)")
    } else {
        status
    };
    Ok(EquilibriumRow {
        modified: modified.seconds,
        modified_iterations: modified.report.iterations,
        modified_attempts: modified.linear.factorizations,
        modified_energy: modified.report.energy,
        lbfgs_iterations,
        lbfgs_evaluations: evaluations.get(),
        lbfgs,
        lbfgs_energy,
        lbfgs_residual,
        lbfgs_stop,
        lbfgs_peak,
        ..newton_row
    })
}

/// [`equilibrium_row`] in a child process of this binary (its own peak
/// memory).
pub fn equilibrium_row_isolated(side: usize) -> Result<EquilibriumRow, String> {
    let mut cmd = std::process::Command::new(super::scaling::child_exe()?);
    cmd.args(["bench", "--equilibrium-size", &side.to_string()]);
    super::scaling::child_json(cmd, &format!("side {side}"))
}

/// The report's section: the table, one child per size.
pub(super) fn section_equilibrium(s: &mut String, plan: &super::Plan, tag: &str) {
    use std::fmt::Write as _;
    let sides: &[usize] = match (plan.quick, plan.million) {
        (true, _) => &[10, 32],
        (false, false) => &[10, 32, 100],
        // 10⁵ cells: minutes for Newton, the L-BFGS budget on top
        (false, true) => &[10, 32, 100, 316],
    };
    let _ = writeln!(s, "\n## 10. Time to equilibrium: Newton against L-BFGS\n");
    let _ = writeln!(
        s,
        "{tag}\nThe pre-stressed planar vertex model (`bench::equilibrium::vertex_sheet`: a side × side hexagonal sheet, vertex springs `½ k (ℓ − ℓ0)²`, `k = {SPRING}`, `ℓ0 = 1/√3`, areas `½ K_A (A − A0)²`, `K_A = {AREA_MODULUS}`, `A0 = {AREA_EXCESS} · √3/2`, vertices perturbed by N(0, {NOISE}²), one vertex and a second one's y fixed) solved from the same start by our Newton (the library's defaults) and by argmin's L-BFGS (memory 10, Moré–Thuente) on the same energy and exact gradient (one assembly of the residual per evaluation), in the same child process (`monolayer bench --equilibrium-size SIDE`), both to `‖g‖₂ ≤ {RELATIVE_TOLERANCE:e} ‖Σ_e |g_e|‖₂` (the gross force at the start). *Factorisations*: numeric factorisations attempted (a tangent that is not positive definite is retried with a diagonal shift) / Newton iterations / iterations that needed a shift; *× factorisation*: Newton's time over one numeric factorisation's (how far above the floor of one factorisation per iteration). *Modified Newton*: the same, a factorisation kept while `‖g‖` contracts by {MODIFIED_CONTRACTION} per iteration (`NewtonOptions::keep_factorization`; the library's default is full Newton). The energies of the three agree to the column *ΔW/W*.\n"
    );
    let table = super::Table::new(
        s,
        &[
            "cells",
            "DOFs",
            "setup (s)",
            "Newton (s)",
            "assembly / factor / solve / line search (s)",
            "factorisations / iterations / shifted",
            "× factorisation",
            "peak (MB)",
            "modified Newton (s)",
            "factorisations / iterations",
            "L-BFGS (s)",
            "L-BFGS iterations (evaluations)",
            "L-BFGS peak (MB)",
            "ΔW/W",
            "L-BFGS / Newton (full · modified)",
        ],
        "rrrrrrrrrrrrrrr",
    );
    for &side in sides {
        let _ = match equilibrium_row_isolated(side) {
            Ok(r) => writeln!(
                s,
                "| {} | {} | {:.3} | {:.3} | {:.3} / {:.3} / {:.3} / {:.3} | {} / {} / {} | {:.1} | {:.0} | {:.3} | {} / {} | {:.3}{} | {} ({}) | {:.0} | {:.1e} | {}{:.1}× · {:.1}× |",
                r.cells,
                r.dofs,
                r.setup,
                r.newton,
                r.assembly,
                r.factor,
                r.solve,
                r.line_search,
                r.attempts,
                r.iterations,
                r.shifted,
                r.factorisations_worth(),
                r.newton_peak / 1e6,
                r.modified,
                r.modified_attempts,
                r.modified_iterations,
                r.lbfgs,
                if r.lbfgs_stop == "converged" {
                    String::new()
                } else {
                    format!(
                        " (stopped: {}, ‖g‖ = {:.1e})",
                        r.lbfgs_stop, r.lbfgs_residual
                    )
                },
                r.lbfgs_iterations,
                r.lbfgs_evaluations,
                r.lbfgs_peak / 1e6,
                r.energy_difference(),
                if r.lbfgs_stop == "converged" {
                    ""
                } else {
                    "> "
                },
                r.lbfgs / (r.setup + r.newton),
                r.lbfgs / (r.setup + r.modified),
            ),
            Err(e) => table.error(s, format_args!("side {side}: {e}")),
        };
    }
    let _ = writeln!(
        s,
        "\nL-BFGS / Newton: L-BFGS's time over Newton's setup + solve (Newton pays the pattern, ordering and symbolic analysis; L-BFGS nothing); `>`: L-BFGS stopped after {LBFGS_BUDGET}× the faster Newton's time (at least {LBFGS_MIN_SECONDS} s) without meeting the criterion."
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sheet_is_a_hexagonal_vertex_model() {
        let sheet = vertex_sheet(4, 1).unwrap();
        let counts: Vec<usize> = sheet.model.groups().iter().map(|g| g.len()).collect();
        // 4 × 4 hexagons: 16 cells; edges 3·16 + boundary corrections
        assert_eq!(sheet.cells, 16);
        assert_eq!(counts[1], 16);
        // a hexagonal patch of n cells has V = 2n + (boundary) vertices and
        // E = V + n − 1 edges (Euler, one outer face)
        let vertices = sheet.model.dofs().n_nodes();
        assert_eq!(counts[0], vertices + 16 - 1);
        let fixed = (0..2 * vertices)
            .filter(|&d| sheet.constraints.is_fixed(d))
            .count();
        assert_eq!(fixed, 3);
    }

    #[test]
    fn newton_and_lbfgs_reach_the_same_equilibrium() {
        let row = equilibrium_row(
            6,
            &NewtonOptions::default(),
            LinearOptions::default(),
            false,
        )
        .unwrap();
        assert!(row.residual <= row.tolerance, "{row:?}");
        assert_eq!(row.lbfgs_stop, "converged", "{row:?}");
        assert!(row.energy_difference() < 1e-8, "{row:?}");
        assert!(row.modified_iterations >= row.iterations, "{row:?}");
        // pre-stressed: the sheet expands and stores energy
        assert!(row.energy > 0.0 && row.iterations >= 3, "{row:?}");
        assert!(row.lbfgs_iterations > row.iterations as u64, "{row:?}");
    }
}
