//! A model with its constraints, ready to solve: the glue between the
//! element world (model, assembler) and the solver world (`Problem`).
//!
//! A system owns its model: the pattern, the scatter map and the symbolic
//! factorisation were built from its connectivity, so the connectivity
//! cannot change behind them — sets are reached through their handles for
//! parameters and history only ([`System::elements_mut`]), and a changed
//! model is a new system ([`System::into_parts`], then [`System::new`] or
//! [`System::rebuilt`]).
//!
//! Adding a set to a system's model does not compile — the field is
//! private, and the model it lends is read-only:
//!
//! ```compile_fail,E0616
//! # use monolayer::prelude::*;
//! fn add_late(system: &mut System, set: ElementSet<NodalLoad>) {
//!     system.model.add(set).unwrap();
//! }
//! ```
//!
//! ```compile_fail,E0596
//! # use monolayer::prelude::*;
//! fn add_late(system: &mut System, set: ElementSet<NodalLoad>) {
//!     system.model().add(set).unwrap();
//! }
//! ```

use crate::assembly::Assembler;
use crate::dofs::{Constraints, DofMap};
use crate::model::{ConnectivityError, ElementSet, Model, SetHandle, SetState, StateMismatch};
use crate::solver::{
    ConvergenceTest, FactorStorage, Inertia, InertiaError, LineSearch, LinearSolver, Newton,
    NewtonOptions, NewtonReport, Observer, OrderingState, Problem, SolveError, SparseCholesky,
    SparseLdlt, inertia, newton,
};
use faer::sparse::SymbolicSparseColMatRef;
use monolayer_elements::Element;

mod mechanisms;
mod penalised;

pub use mechanisms::MechanismReport;
pub use penalised::{PenalisedReport, Polish};

/// Why a system could not be set up, or a constraint value not changed.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The connectivity does not fit the model.
    #[error(transparent)]
    Connectivity(#[from] ConnectivityError),
    /// A bar network names a node it does not have.
    #[error("{what} names node {node}, but the network has {nodes} nodes")]
    NoSuchNode {
        /// What names it (a bar, a load, a support).
        what: &'static str,
        /// The node named.
        node: usize,
        /// Nodes the network has.
        nodes: usize,
    },
    /// A support names a component the nodes do not have.
    #[error("a support of node {node} names component {component} (nodes have {dim})")]
    NoSuchComponent {
        /// The node.
        node: usize,
        /// The component named.
        component: usize,
        /// The components a node has.
        dim: usize,
    },
    /// A bar's law cannot be made from its parameters.
    #[error("bar {bar}: {source}")]
    Law {
        /// The bar (its index in the network).
        bar: usize,
        /// Why.
        source: monolayer_elements::law::LawError,
    },
    /// A network rebuilt after a change is not the previous one with bars
    /// appended (see [`crate::network::BarNetworkN::rebuild`]).
    #[error(
        "bar {bar} {why}: a rebuild keeps the history of the bars the previous system had, in their order"
    )]
    NotAContinuation {
        /// The first bar that does not match.
        bar: usize,
        /// How it differs.
        why: &'static str,
    },
    /// A value was given for a DOF that is not constrained (the unknowns
    /// were fixed when the system was built).
    #[error("DOF {0} is not constrained: a value can be prescribed only to a constrained DOF")]
    NotConstrained(usize),
    /// The sparse symbolic analysis failed (out of memory).
    #[error("sparse symbolic analysis failed: {0:?}")]
    Symbolic(faer::sparse::FaerError),
}

/// The reactions of a solved state: the residual at the constrained DOFs
/// (the force the constraints exert is its negative).
#[derive(Clone, Debug, PartialEq)]
pub struct Reactions {
    dofs: DofMap,
    at: Vec<(usize, f64)>,
}

impl Reactions {
    /// `(DOF, reaction)` of every constrained DOF, in ascending order.
    pub fn iter(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.at.iter().copied()
    }

    /// The reaction at DOF `d` (`None` if it is free).
    pub fn at(&self, d: usize) -> Option<f64> {
        self.at
            .binary_search_by_key(&d, |&(k, _)| k)
            .ok()
            .map(|k| self.at[k].1)
    }

    /// The reaction at node `i`, one value per component (0 for a free
    /// component).
    pub fn node(&self, i: usize) -> Vec<f64> {
        self.dofs
            .node_dofs(i)
            .map(|d| self.at(d).unwrap_or(0.0))
            .collect()
    }

    /// The nodes with a constrained component, ascending, each with its
    /// reaction (0 for a free component).
    pub fn by_node(&self) -> Vec<(usize, Vec<f64>)> {
        let mut nodes: Vec<usize> = self
            .at
            .iter()
            .filter_map(|&(d, _)| self.dofs.node_of(d).map(|(i, _)| i))
            .collect();
        nodes.dedup();
        nodes.into_iter().map(|i| (i, self.node(i))).collect()
    }

    /// Σ of component `c` over `nodes` (the total reaction on a side).
    pub fn sum(&self, nodes: &[usize], c: usize) -> f64 {
        nodes
            .iter()
            .filter_map(|&i| self.at(self.dofs.node(i, c)))
            .sum()
    }

    /// Σ of every component over every constrained node: minus the total
    /// external load at equilibrium.
    pub fn total(&self) -> Vec<f64> {
        let mut t = vec![0.0; self.dofs.dim()];
        for &(d, r) in &self.at {
            if let Some((_, c)) = self.dofs.node_of(d) {
                t[c] += r;
            }
        }
        t
    }
}

/// A model, its constraints, its assembler and its linear solver — the
/// pattern analysed once; solve as many times (load steps) as needed while
/// the topology stays.
pub struct System {
    model: Model,
    constraints: Constraints,
    assembler: Assembler,
    linear: SparseCholesky,
}

impl System {
    /// Analyses the pattern of `model` under `constraints`.
    pub fn new(model: Model, constraints: Constraints) -> Result<Self, SetupError> {
        let assembler = Assembler::new(&model, &constraints)?;
        let linear = SparseCholesky::new(assembler.pattern()).map_err(SetupError::Symbolic)?;
        Ok(Self {
            model,
            constraints,
            assembler,
            linear,
        })
    }

    /// [`System::new`] for a model whose tangent pattern changed only
    /// locally from `previous`'s — a remodelled topology over the same
    /// DOFs: the linear solver inherits `previous`'s fill-reducing
    /// ordering instead of computing one, a nested dissection repaired
    /// where new couplings cross its separators
    /// ([`SparseCholesky::with_ordering_of`]; a fresh ordering when the DOF
    /// count differs or the fill has grown).
    pub fn rebuilt(
        model: Model,
        constraints: Constraints,
        previous: &System,
    ) -> Result<Self, SetupError> {
        Self::rebuilt_in(model, constraints, previous, FactorStorage::default())
    }

    /// [`System::rebuilt`], its factor in `storage` — taken from a system
    /// or map done with it ([`System::take_factor_storage`]), so that the
    /// new factor's memory is already in place (a remodelled run cycles
    /// one factor's storage through its systems and maps).
    pub fn rebuilt_in(
        model: Model,
        constraints: Constraints,
        previous: &System,
        storage: FactorStorage,
    ) -> Result<Self, SetupError> {
        let assembler = Assembler::new(&model, &constraints)?;
        let linear =
            SparseCholesky::with_ordering_of_in(assembler.pattern(), &previous.linear, storage)
                .map_err(SetupError::Symbolic)?;
        Ok(Self {
            model,
            constraints,
            assembler,
            linear,
        })
    }

    /// Hands its factor's storage on ([`SparseCholesky::take_storage`]):
    /// for a system about to be replaced ([`System::rebuilt_in`]). Its
    /// last factorisation is gone; a later one allocates anew.
    pub fn take_factor_storage(&mut self) -> FactorStorage {
        self.linear.take_storage()
    }

    /// Gives it back a factor's storage (what [`System::take_factor_storage`]
    /// took, when it is kept after all).
    pub fn give_factor_storage(&mut self, storage: FactorStorage) {
        self.linear.give_storage(storage);
    }

    /// The fill-reducing ordering of its linear solver, as a checkpoint
    /// saves it (see [`SparseCholesky::ordering_state`]).
    pub fn ordering_state(&self) -> Option<OrderingState> {
        self.linear.ordering_state()
    }

    /// Re-analyses its linear solver exactly as the system `state` was
    /// saved from (same model and constraints), so that a restarted run
    /// factorises bit for bit as the run did ([`SparseCholesky::restored`]).
    pub fn restore_ordering(&mut self, state: &OrderingState) -> Result<(), SetupError> {
        self.linear =
            SparseCholesky::restored(self.assembler.pattern(), self.linear.options(), state)
                .map_err(SetupError::Symbolic)?;
        Ok(())
    }

    /// Puts back every element's parameters and history
    /// ([`Model::restore_state`]); connectivity is untouched.
    pub fn restore_elements(&mut self, saved: &[SetState]) -> Result<(), StateMismatch> {
        self.model.restore_state(saved)
    }

    /// The model (read-only: its connectivity made the pattern).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The set of `handle` (`None` for a handle of another model).
    pub fn set<E: Element + 'static>(&self, handle: SetHandle<E>) -> Option<&ElementSet<E>> {
        self.model.get(handle)
    }

    /// The elements of the set of `handle`, mutable — parameters and
    /// history, not connectivity (`None` for a handle of another model).
    pub fn elements_mut<E: Element + 'static>(&mut self, handle: SetHandle<E>) -> Option<&mut [E]> {
        self.model.get_mut(handle).map(|s| s.elements_mut())
    }

    /// Commits the converged state `u` to every element (history moves
    /// forward).
    pub fn commit(&mut self, u: &[f64]) {
        self.model.commit(u);
    }

    /// Sets the time step of every element.
    pub fn set_time_step(&mut self, dt: f64) {
        self.model.set_time_step(dt);
    }

    /// The constraints.
    pub fn constraints(&self) -> &Constraints {
        &self.constraints
    }

    /// Prescribes the constrained DOF `d` to `value` for the next solves;
    /// an error if `d` is free (which DOFs are unknowns was fixed when the
    /// system was built).
    pub fn prescribe(&mut self, d: usize, value: f64) -> Result<(), SetupError> {
        if self.constraints.set_value(d, value) {
            Ok(())
        } else {
            Err(SetupError::NotConstrained(d))
        }
    }

    /// The model and its constraints back (to change the model and build a
    /// new system).
    pub fn into_parts(self) -> (Model, Constraints) {
        (self.model, self.constraints)
    }

    /// The assembler (pattern, free DOFs, evaluation path).
    pub fn assembler(&self) -> &Assembler {
        &self.assembler
    }

    /// Mutable access to the assembler's options (path, parallelism).
    pub fn assembler_mut(&mut self) -> &mut Assembler {
        &mut self.assembler
    }

    /// The default linear solver (its statistics, its ordering).
    pub fn linear(&self) -> &SparseCholesky {
        &self.linear
    }

    fn check_state(&self, u: &[f64]) -> Result<(), SolveError> {
        if u.len() != self.model.ndofs() {
            return Err(SolveError::StateLength {
                expected: self.model.ndofs(),
                given: u.len(),
            });
        }
        Ok(())
    }

    /// The start of a solve from the global state `u`: checked, the
    /// constraints applied to it, its free DOFs gathered.
    fn free_start(&self, u: &mut [f64]) -> Result<Vec<f64>, SolveError> {
        self.check_state(u)?;
        self.constraints.apply(u);
        let free = self.assembler.free();
        let mut x = vec![0.0; free.len()];
        free.gather(u, &mut x);
        Ok(x)
    }

    /// Solves for equilibrium from the global state `u`: prescribed DOFs
    /// take their values ([`Constraints::prescribe`]), held ones keep the
    /// values they have in `u`. A loaded structure its supports do not
    /// hold is refused before any iteration ([`SolveError::Unsupported`]).
    /// On error `u` holds the last accepted iterate.
    pub fn solve<O: Observer + ?Sized>(
        &mut self,
        u: &mut [f64],
        options: &NewtonOptions,
        observer: &mut O,
    ) -> Result<NewtonReport, SolveError> {
        if let Some((name, value, why)) = options.first_invalid() {
            return Err(SolveError::InvalidOption { name, value, why });
        }
        let mut x = self.free_start(u)?;
        self.check_supported(u, &options.tolerances)?;
        let mut problem = ModelProblem::new(&self.model, &self.assembler, u);
        let result = newton(&mut problem, &mut x, &mut self.linear, options, observer);
        self.assembler.free().scatter(&x, u);
        result
    }

    /// [`System::solve`] with Newton's policies of your choice: another
    /// linear solver (e.g. [`crate::solver::SparseLdlt`] analysed for
    /// [`Assembler::pattern`]), line search or convergence test.
    pub fn solve_with<L, S, C, O>(
        &mut self,
        u: &mut [f64],
        newton: &mut Newton<L, S, C>,
        observer: &mut O,
    ) -> Result<NewtonReport, SolveError>
    where
        L: LinearSolver,
        S: LineSearch,
        C: ConvergenceTest,
        O: Observer + ?Sized,
    {
        let mut x = self.free_start(u)?;
        self.check_supported(u, &newton.convergence)?;
        let mut problem = ModelProblem::new(&self.model, &self.assembler, u);
        let result = newton.solve(&mut problem, &mut x, observer);
        self.assembler.free().scatter(&x, u);
        result
    }

    /// The global residual at `u`: zero (to tolerance) at free DOFs after a
    /// solve, the reaction force at prescribed ones.
    ///
    /// Panics if `u` is not one value per DOF of the model (a programming
    /// error: every caller builds `u` from this model's DOF layout).
    pub fn residual(&self, u: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; u.len()];
        self.assembler.assemble(&self.model, u, &mut g, None, None);
        g
    }

    /// The reactions at `u`: the residual at every constrained DOF.
    ///
    /// Panics as [`System::residual`] does.
    pub fn reactions(&self, u: &[f64]) -> Reactions {
        self.reactions_from(&self.residual(u))
    }

    /// [`System::reactions`] from the residual `g` already assembled.
    pub fn reactions_from(&self, g: &[f64]) -> Reactions {
        Reactions {
            dofs: *self.model.dofs(),
            at: self.constraints.fixed_dofs().map(|d| (d, g[d])).collect(),
        }
    }

    /// The total energy at `u`.
    ///
    /// Panics as [`System::residual`] does.
    pub fn energy(&self, u: &[f64]) -> f64 {
        self.assembler.energy(&self.model, u)
    }

    /// A load-step predictor from the path of equilibria. `u` is the last
    /// equilibrium `start` with the constrained DOFs moved (the grips) — a
    /// state whose boundary layer at the grips costs Newton iterations that
    /// grow with the model's size. When the grips moved along the direction
    /// they moved the step before (from `previous[0]`, the equilibrium
    /// before `start`; `previous[1]`, the one before it, if any), the free
    /// DOFs are extrapolated along the path of the equilibria, parametrised
    /// by the grips' progress (the increment of the constrained DOFs
    /// projected on the last one): the secant through `previous[0]` and
    /// `start`, and the quadratic through all three when there are three.
    /// No factorisation, no assembly but up to three energies: the
    /// candidate of lowest energy is kept if it lowers the energy of `u`.
    /// Returns whether one was kept. With no previous equilibrium (a first
    /// step), see [`System::predict_linear`].
    pub fn predict_extrapolated(
        &self,
        previous: &[Vec<f64>],
        start: &[f64],
        u: &mut [f64],
    ) -> bool {
        let n = u.len();
        let Some(last) = previous
            .first()
            .filter(|p| p.len() == n && start.len() == n)
        else {
            return false;
        };
        let older = previous.get(1).filter(|p| p.len() == n);
        // the grips' progress to `u` and back to `older`, in units of their
        // last increment
        let (mut ahead, mut behind, mut norm2) = (0.0, 0.0, 0.0);
        for d in self.constraints().fixed_dofs() {
            let then = start[d] - last[d];
            ahead += (u[d] - start[d]) * then;
            behind += older.map_or(0.0, |o| (last[d] - o[d]) * then);
            norm2 += then * then;
        }
        let (s, b) = (ahead / norm2, behind / norm2);
        if !(s.is_finite() && s > 0.0) {
            return false;
        }
        // Lagrange weights at progress s of the equilibria at 0 (start),
        // −1 (last) and −1 − b (older)
        let secant = [(1.0 + s, start), (-s, last.as_slice())];
        let quadratic = older.filter(|_| b.is_finite() && b > 0.0).map(|o| {
            [
                ((s + 1.0) * (s + 1.0 + b) / (1.0 + b), start),
                (-s * (s + 1.0 + b) / b, last.as_slice()),
                (s * (s + 1.0) / ((1.0 + b) * b), o.as_slice()),
            ]
        });
        let free = self.assembler().free().global();
        let mut trial = u.to_vec();
        let mut best: Option<(f64, Vec<f64>)> = None;
        let plain = self.energy(u);
        for weights in std::iter::once(&secant[..]).chain(quadratic.as_ref().map(|q| &q[..])) {
            for &d in free {
                let d = d as usize;
                trial[d] = weights.iter().map(|(w, x)| w * x[d]).sum();
            }
            let energy = self.energy(&trial);
            if energy < best.as_ref().map_or(plain, |b| b.0) {
                best = Some((energy, trial.clone()));
            }
        }
        match best {
            Some((_, state)) => {
                u.copy_from_slice(&state);
                true
            }
            None => false,
        }
    }

    /// The linearised response of the free DOFs to the constrained DOFs'
    /// move from `start` (an equilibrium, or close to one) to their values
    /// in `u` (the free DOFs start from `start`'s): the tangent `K` at
    /// `start` is assembled and factorised (shifted if not positive
    /// definite) and the free DOFs step by `δ` with
    /// `K_ff δ = −K_fp Δu_p − g_f(start)` — `K_fp Δu_p` by a central
    /// difference of the residual along `Δu_p = u − start` (the pattern
    /// holds only the free DOFs), `g_f(start)` whatever imbalance is left
    /// there. A load step that moves the grips alone leaves a boundary
    /// layer at them whose tangent is often indefinite; this one starts
    /// the step near the new equilibrium instead — the load-step
    /// predictor's first step, which has no previous equilibrium to
    /// extrapolate from ([`System::predict_extrapolated`]). The step is kept,
    /// halved up to three times, only if it lowers the energy of `u`.
    /// Costs a tangent assembly, a factorisation, two residuals and up to
    /// five energies. Returns whether it was kept (`false` also for a state
    /// of another length, constrained DOFs that did not move, or a tangent
    /// that cannot be factorised).
    pub fn predict_linear(&mut self, start: &[f64], u: &mut [f64]) -> bool {
        let n = self.model.ndofs();
        if start.len() != n || u.len() != n {
            return false;
        }
        self.constraints.apply(u);
        let mut increment = vec![0.0; n];
        for d in self.constraints.fixed_dofs() {
            increment[d] = u[d] - start[d];
        }
        let size = increment.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        if !(size > 0.0 && size.is_finite()) {
            return false;
        }
        let mut imbalance = vec![0.0; n];
        let mut values = vec![0.0; self.assembler.nnz()];
        self.assembler
            .assemble(&self.model, start, &mut imbalance, None, Some(&mut values));
        // the free DOFs' forces when the constrained ones move by
        // ±h Δu_p: their difference over 2h is K_fp Δu_p to O(h²); the
        // move is ~ε^(1/3) of the model's reach (the diagonal of its
        // nodes' bounding box, or the increment), in whatever units the
        // model has — where it lies does not matter
        let reach = self.model.dofs().extent(start).max(size);
        let h = DIFFERENCE_STEP * reach / size;
        let along = |sign: f64| -> Vec<f64> {
            let moved: Vec<f64> = start
                .iter()
                .zip(&increment)
                .map(|(s, d)| s + sign * h * d)
                .collect();
            self.residual(&moved)
        };
        let (plus, minus) = (along(1.0), along(-1.0));
        let free = self.assembler.free();
        let mut step: Vec<f64> = free
            .global()
            .iter()
            .map(|&d| {
                let d = d as usize;
                -(plus[d] - minus[d]) / (2.0 * h) - imbalance[d]
            })
            .collect();
        self.linear.begin_solve();
        let Some(factorization) = self
            .linear
            .factor(&values, self.assembler.diagonal(), false)
        else {
            return false;
        };
        factorization.solve_in_place(&mut step);
        if !step.iter().all(|s| s.is_finite()) {
            return false;
        }
        let before = self.energy(u);
        let mut trial = u.to_vec();
        let mut alpha = 1.0;
        for _ in 0..4 {
            for (&d, s) in free.global().iter().zip(&step) {
                trial[d as usize] = start[d as usize] + alpha * s;
            }
            if self.energy(&trial) < before {
                u.copy_from_slice(&trial);
                return true;
            }
            alpha *= 0.5;
        }
        false
    }

    /// The assembled tangent at `u` over the free DOFs as a full symmetric
    /// `sprs` matrix (both triangles, CSC; unknown `k` is global DOF
    /// `assembler().free().global()[k]`), and the residual there — for a
    /// user to inspect, or write as Matrix Market ([`crate::export`]).
    ///
    /// Panics as [`System::residual`] does.
    pub fn tangent(&self, u: &[f64]) -> (sprs::CsMat<f64>, Vec<f64>) {
        let mut g = vec![0.0; u.len()];
        let mut values = vec![0.0; self.assembler.nnz()];
        self.assembler
            .assemble(&self.model, u, &mut g, None, Some(&mut values));
        let p = self.assembler.pattern();
        let n = p.ncols();
        let mut t = sprs::TriMat::with_capacity((n, n), 2 * values.len());
        for c in 0..n {
            for (k, r) in p.col_range(c).zip(p.row_idx_of_col(c)) {
                t.add_triplet(r, c, values[k]);
                if r != c {
                    t.add_triplet(c, r, values[k]);
                }
            }
        }
        let free = self.assembler.free();
        let residual = free.global().iter().map(|&d| g[d as usize]).collect();
        (t.to_csc(), residual)
    }

    /// The inertia of the tangent at `u` on the free DOFs
    /// ([`crate::solver::inertia()`]): its eigenvalues below `−τ`, within
    /// `±τ` (zero-energy modes: a floppy network, a mechanism) and above
    /// `τ`, `τ` a rotation- and stiffness-scale-invariant 10⁻¹⁰ of the
    /// largest node block, counted by two `LBLᵀ` factorisations (of
    /// `K ± τI`) on a fresh analysis of the pattern.
    pub fn inertia(&mut self, u: &[f64]) -> Result<Inertia, InertiaError> {
        let mut g = vec![0.0; u.len()];
        let mut values = vec![0.0; self.assembler.nnz()];
        self.assembler
            .assemble(&self.model, u, &mut g, None, Some(&mut values));
        let dofs = self.model.dofs();
        let global = self.assembler.free().global();
        // a node's free components form its block; an extra DOF is one
        let block: Vec<usize> = global
            .iter()
            .map(|&d| {
                dofs.node_of(d as usize)
                    .map_or(dofs.n_nodes() + d as usize, |(i, _)| i)
            })
            .collect();
        let pattern = self.assembler.pattern();
        let mut ldlt = SparseLdlt::new(pattern).map_err(InertiaError::Analysis)?;
        inertia(
            pattern,
            &values,
            self.assembler.diagonal(),
            &block,
            &mut ldlt,
        )
    }
}

/// The relative move of [`System::predict_linear`]'s central difference:
/// about the cube root of `f64`'s epsilon, which balances the difference's
/// truncation error against its round-off.
const DIFFERENCE_STEP: f64 = 6e-6;

/// The model restricted to its free DOFs, as Newton sees it: a
/// [`Problem`] for a solver of your own (or a benchmark's timed wrapper).
pub struct ModelProblem<'a> {
    model: &'a Model,
    assembler: &'a Assembler,
    u: Vec<f64>,
    g: Vec<f64>,
    gross: Vec<f64>,
    force_scale: Option<f64>,
    load_scale: f64,
    /// [`Problem::units`]: `None` unless node coordinates and extra DOFs
    /// are both free.
    units: Option<Vec<usize>>,
}

impl<'a> ModelProblem<'a> {
    /// The problem at the global state `u` (prescribed DOFs keep theirs).
    pub fn new(model: &'a Model, assembler: &'a Assembler, u: &[f64]) -> Self {
        let groups = model.groups();
        let load_scale = if groups.iter().any(|g| g.is_load()) {
            let loads = crate::assembly::residual_of(model, u, |k| groups[k].is_load());
            let free = assembler.free().global();
            free.iter()
                .map(|&d| loads[d as usize].powi(2))
                .sum::<f64>()
                .sqrt()
        } else {
            0.0
        };
        // the unknowns' units: a node's coordinate (0) or an extra DOF
        // (1); kept only when both are free
        let dofs = model.dofs();
        let units: Vec<usize> = assembler
            .free()
            .global()
            .iter()
            .map(|&d| usize::from(dofs.node_of(d as usize).is_none()))
            .collect();
        let mixed = units
            .first()
            .is_some_and(|&f| units.iter().any(|&k| k != f));
        Self {
            model,
            assembler,
            u: u.to_vec(),
            g: vec![0.0; u.len()],
            gross: vec![0.0; u.len()],
            force_scale: None,
            load_scale,
            units: mixed.then_some(units),
        }
    }

    /// Energy; the free part of the residual into `g`; the tangent and the
    /// gross force if asked.
    pub fn evaluate(&mut self, x: &[f64], g: &mut [f64], values: Option<&mut [f64]>) -> f64 {
        let free = self.assembler.free();
        free.scatter(x, &mut self.u);
        let with_tangent = values.is_some();
        let gross = with_tangent.then_some(self.gross.as_mut_slice());
        let w = self
            .assembler
            .assemble(self.model, &self.u, &mut self.g, gross, values);
        for (gk, &d) in g.iter_mut().zip(free.global()) {
            *gk = self.g[d as usize];
        }
        if with_tangent {
            let s: f64 = free
                .global()
                .iter()
                .map(|&d| self.gross[d as usize].powi(2))
                .sum();
            self.force_scale = Some(s.sqrt());
        }
        w
    }
}

impl Problem for ModelProblem<'_> {
    fn dim(&self) -> usize {
        self.assembler.free().len()
    }

    fn pattern(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.assembler.pattern()
    }

    fn diagonal(&self) -> &[usize] {
        self.assembler.diagonal()
    }

    fn energy(&mut self, x: &[f64]) -> f64 {
        self.assembler.free().scatter(x, &mut self.u);
        self.assembler.energy(self.model, &self.u)
    }

    fn residual(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        self.evaluate(x, g, None)
    }

    fn residual_tangent(&mut self, x: &[f64], g: &mut [f64], values: &mut [f64]) -> f64 {
        self.evaluate(x, g, Some(values))
    }

    fn force_scale(&self) -> Option<f64> {
        self.force_scale
    }

    fn load_scale(&self) -> Option<f64> {
        Some(self.load_scale)
    }

    fn units(&self) -> Option<&[usize]> {
        self.units.as_deref()
    }
}
