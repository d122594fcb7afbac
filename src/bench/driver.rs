//! Instrumented solving: a [`Problem`] over a model that times its own
//! assembly, an optional finite-difference tangent, and a best-of-N timer.
//! The scene tables and the scaling table share it, so every split
//! (assembly / factorisation / solve / line search) is measured the same way.

use faer::sparse::SymbolicSparseColMatRef;
use monolayer::assembly::Assembler;
use monolayer::dofs::Constraints;
use monolayer::model::Model;
use monolayer::solver::{
    LinearOptions, LinearStats, NewtonOptions, NewtonReport, Problem, SolveError, SparseCholesky,
    newton,
};
use monolayer::system::ModelProblem;
use monolayer_elements::EvalPath;
use std::time::Instant;

/// How the tangent is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tangent {
    /// Assembled from the elements along this path.
    Elements(EvalPath),
    /// Central differences of the assembled residual, one column pair per
    /// free DOF (what a Jacobian-free user of a generic Newton pays).
    FiniteDifference,
    /// Central differences, columns grouped by a distance-2 colouring of
    /// the pattern (one residual pair per colour).
    ColouredFiniteDifference,
}

/// Time spent per stage (s), accumulated over a solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Split {
    /// Residual + tangent assembly.
    pub assembly: f64,
    /// Energy / residual evaluations of the line search.
    pub line_search: f64,
    /// Assemblies of residual + tangent.
    pub assemblies: usize,
}

/// A model restricted to its free DOFs, timing what it evaluates.
pub struct TimedProblem<'a> {
    inner: ModelProblem<'a>,
    tangent: Tangent,
    colours: Option<Vec<Vec<usize>>>,
    /// The time split so far.
    pub split: Split,
}

impl<'a> TimedProblem<'a> {
    /// The problem at the global state `u` (prescribed DOFs keep theirs).
    pub fn new(model: &'a Model, assembler: &'a Assembler, u: &[f64], tangent: Tangent) -> Self {
        let colours = (tangent == Tangent::ColouredFiniteDifference)
            .then(|| distance2_colouring(assembler.pattern()));
        Self {
            inner: ModelProblem::new(model, assembler, u),
            tangent,
            colours,
            split: Split::default(),
        }
    }

    /// The tangent by central differences of the residual.
    fn fd_tangent(&mut self, x: &[f64], values: &mut [f64]) {
        let n = x.len();
        let pattern = self.inner.pattern();
        let (col_ptr, row_idx) = (pattern.col_ptr().to_vec(), pattern.row_idx().to_vec());
        let scale = x.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let h = f64::EPSILON.cbrt() * scale;
        let (mut xp, mut gp, mut gm) = (x.to_vec(), vec![0.0; n], vec![0.0; n]);
        let groups: Vec<Vec<usize>> = match &self.colours {
            Some(c) => c.clone(),
            None => (0..n).map(|j| vec![j]).collect(),
        };
        for group in &groups {
            for &j in group {
                xp[j] = x[j] + h;
            }
            self.inner.evaluate(&xp, &mut gp, None);
            for &j in group {
                xp[j] = x[j] - h;
            }
            self.inner.evaluate(&xp, &mut gm, None);
            for &j in group {
                xp[j] = x[j];
            }
            // column j's entries: rows r ≥ j of column j, and (symmetry)
            // rows j of columns c < j — take the lower triangle only
            for &j in group {
                for p in col_ptr[j]..col_ptr[j + 1] {
                    let r = row_idx[p];
                    values[p] = (gp[r] - gm[r]) / (2.0 * h);
                }
            }
        }
    }
}

impl Problem for TimedProblem<'_> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn pattern(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.inner.pattern()
    }
    fn diagonal(&self) -> &[usize] {
        self.inner.diagonal()
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        let t = Instant::now();
        let w = self.inner.energy(x);
        self.split.line_search += t.elapsed().as_secs_f64();
        w
    }
    fn residual(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let t = Instant::now();
        let w = self.inner.evaluate(x, g, None);
        self.split.line_search += t.elapsed().as_secs_f64();
        w
    }
    fn residual_tangent(&mut self, x: &[f64], g: &mut [f64], values: &mut [f64]) -> f64 {
        let t = Instant::now();
        let w = match self.tangent {
            Tangent::Elements(_) => self.inner.evaluate(x, g, Some(values)),
            Tangent::FiniteDifference | Tangent::ColouredFiniteDifference => {
                let w = self.inner.evaluate(x, g, None);
                self.fd_tangent(x, values);
                w
            }
        };
        self.split.assembly += t.elapsed().as_secs_f64();
        self.split.assemblies += 1;
        w
    }
}

/// A greedy distance-2 colouring of the symmetric pattern whose lower
/// triangle is `pattern`: columns of one colour share no row, so one
/// residual difference recovers all of them.
pub fn distance2_colouring(pattern: SymbolicSparseColMatRef<'_, usize>) -> Vec<Vec<usize>> {
    let n = pattern.ncols();
    // full adjacency lists (with the diagonal)
    let mut adj: Vec<Vec<usize>> = (0..n).map(|c| vec![c]).collect();
    for c in 0..n {
        for r in pattern.row_idx_of_col(c) {
            if r != c {
                adj[c].push(r);
                adj[r].push(c);
            }
        }
    }
    let mut colour = vec![usize::MAX; n];
    let mut forbidden: Vec<usize> = Vec::new();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for j in 0..n {
        for &r in &adj[j] {
            for &k in &adj[r] {
                if colour[k] != usize::MAX {
                    if forbidden.len() <= colour[k] {
                        forbidden.resize(colour[k] + 1, usize::MAX);
                    }
                    forbidden[colour[k]] = j;
                }
            }
        }
        let c = (0..).find(|&c| forbidden.get(c) != Some(&j)).unwrap_or(0);
        colour[j] = c;
        if groups.len() <= c {
            groups.resize(c + 1, Vec::new());
        }
        groups[c].push(j);
    }
    groups
}

/// One instrumented Newton solve.
#[derive(Clone, Copy, Debug)]
pub struct TimedSolve {
    /// Newton's report.
    pub report: NewtonReport,
    /// Wall time of the solve (s).
    pub seconds: f64,
    /// Assembly and line search.
    pub split: Split,
    /// The linear solver's counters (this solve only).
    pub linear: LinearStats,
}

/// A model, its assembler and its linear solver: one topology, any number
/// of timed solves.
pub struct TimedSystem {
    /// The model.
    pub model: Model,
    /// Its assembler (path, parallelism).
    pub assembler: Assembler,
    /// The linear solver.
    pub linear: SparseCholesky,
    /// Seconds to build the assembler (pattern and scatter map).
    pub pattern_seconds: f64,
}

impl TimedSystem {
    /// Analyses `model` under `constraints`.
    pub fn new(
        model: Model,
        constraints: &Constraints,
        options: LinearOptions,
    ) -> Result<Self, String> {
        let t = Instant::now();
        let assembler = Assembler::new(&model, constraints).map_err(|e| e.to_string())?;
        let pattern_seconds = t.elapsed().as_secs_f64();
        let linear = SparseCholesky::with_options(assembler.pattern(), options)
            .map_err(|e| format!("{e:?}"))?;
        Ok(Self {
            model,
            assembler,
            linear,
            pattern_seconds,
        })
    }

    /// Solves from `u` (in place) with the tangent `tangent` by Newton (on
    /// the free DOFs, with this system's linear solver), timing the whole
    /// solve and its stages.
    pub fn solve(
        &mut self,
        u: &mut [f64],
        options: &NewtonOptions,
        tangent: Tangent,
    ) -> Result<TimedSolve, SolveError> {
        if let Tangent::Elements(path) = tangent {
            self.assembler.path = path;
        }
        let before = self.linear.stats();
        let t = Instant::now();
        let free = self.assembler.free();
        let mut x = vec![0.0; free.len()];
        free.gather(u, &mut x);
        let mut problem = TimedProblem::new(&self.model, &self.assembler, u, tangent);
        let report = newton(&mut problem, &mut x, &mut self.linear, options, &mut ());
        self.assembler.free().scatter(&x, u);
        let seconds = t.elapsed().as_secs_f64();
        let after = self.linear.stats();
        let linear = LinearStats {
            factorizations: after.factorizations - before.factorizations,
            factor_seconds: after.factor_seconds - before.factor_seconds,
            solves: after.solves - before.solves,
            solve_seconds: after.solve_seconds - before.solve_seconds,
            ..after
        };
        Ok(TimedSolve {
            report: report?,
            seconds,
            split: problem.split,
            linear,
        })
    }

    /// The global residual at `u`.
    pub fn residual(&self, u: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; u.len()];
        self.assembler.assemble(&self.model, u, &mut g, None, None);
        g
    }
}

/// The best (smallest) of `repeats` runs of `f`, in seconds, with the last
/// run's value.
pub fn best_of<T>(repeats: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(v);
    }
    (best, last.expect("at least one run"))
}

/// Resets this process's peak resident memory (`VmHWM`) to the current
/// resident size (Linux `clear_refs`); false when that is not available.
pub fn reset_peak_memory() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Peak resident memory of this process (`VmHWM`, bytes), if known.
pub fn peak_memory() -> Option<f64> {
    monolayer::run::process_peak_memory().map(|b| b as f64)
}
