//! A model with its constraints, ready to solve: the glue between the
//! element world (model, assembler) and the solver world (`Problem`).

use crate::assembly::Assembler;
use crate::dofs::Constraints;
use crate::model::{ConnectivityError, Model};
use crate::solver::{
    NewtonOptions, NewtonReport, Observer, Problem, SolveError, SparseCholesky, newton,
};
use faer::sparse::SymbolicSparseColMatRef;

/// Why a system could not be set up.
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
    /// A support names a component other than 0 (x) or 1 (y).
    #[error("a support of node {node} names component {component} (0: x, 1: y)")]
    NoSuchComponent {
        /// The node.
        node: usize,
        /// The component named.
        component: usize,
    },
    /// The sparse symbolic analysis failed (out of memory).
    #[error("sparse symbolic analysis failed: {0:?}")]
    Symbolic(faer::sparse::FaerError),
}

/// A model, its constraints, its assembler and its linear solver — the
/// pattern analysed once; solve as many times (load steps) as needed while
/// the topology stays.
pub struct System {
    /// The element groups.
    pub model: Model,
    /// The prescribed DOFs.
    pub constraints: Constraints,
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
    /// ordering instead of computing one ([`SparseCholesky::with_ordering_of`];
    /// a fresh ordering when the DOF count differs or the fill has grown).
    pub fn rebuilt(
        model: Model,
        constraints: Constraints,
        previous: &System,
    ) -> Result<Self, SetupError> {
        let assembler = Assembler::new(&model, &constraints)?;
        let linear = SparseCholesky::with_ordering_of(assembler.pattern(), &previous.linear)
            .map_err(SetupError::Symbolic)?;
        Ok(Self {
            model,
            constraints,
            assembler,
            linear,
        })
    }

    /// The assembler (pattern, free DOFs, evaluation path).
    pub fn assembler(&self) -> &Assembler {
        &self.assembler
    }

    /// Mutable access to the assembler's options (path, parallelism).
    pub fn assembler_mut(&mut self) -> &mut Assembler {
        &mut self.assembler
    }

    /// Solves for equilibrium from the global state `u` (prescribed DOFs
    /// keep their values in `u`). On error `u` holds the last accepted
    /// iterate.
    pub fn solve<O: Observer + ?Sized>(
        &mut self,
        u: &mut [f64],
        options: &NewtonOptions,
        observer: &mut O,
    ) -> Result<NewtonReport, SolveError> {
        if u.len() != self.model.ndofs() {
            return Err(SolveError::StateLength {
                expected: self.model.ndofs(),
                given: u.len(),
            });
        }
        let free = self.assembler.free();
        let mut x = vec![0.0; free.len()];
        free.gather(u, &mut x);
        let mut problem = ModelProblem::new(&self.model, &self.assembler, u);
        let result = newton(&mut problem, &mut x, &mut self.linear, options, observer);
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
        self.assembler.assemble(&self.model, u, &mut g, None);
        g
    }

    /// The total energy at `u`.
    ///
    /// Panics as [`System::residual`] does.
    pub fn energy(&self, u: &[f64]) -> f64 {
        self.assembler.energy(&self.model, u)
    }
}

/// The model restricted to its free DOFs, as Newton sees it.
pub(crate) struct ModelProblem<'a> {
    model: &'a Model,
    assembler: &'a Assembler,
    u: Vec<f64>,
    g: Vec<f64>,
}

impl<'a> ModelProblem<'a> {
    /// The problem at the global state `u` (prescribed DOFs keep theirs).
    pub(crate) fn new(model: &'a Model, assembler: &'a Assembler, u: &[f64]) -> Self {
        Self {
            model,
            assembler,
            u: u.to_vec(),
            g: vec![0.0; u.len()],
        }
    }

    /// Energy; the free part of the residual into `g`; the tangent if asked.
    pub(crate) fn evaluate(&mut self, x: &[f64], g: &mut [f64], values: Option<&mut [f64]>) -> f64 {
        let free = self.assembler.free();
        free.scatter(x, &mut self.u);
        let w = self
            .assembler
            .assemble(self.model, &self.u, &mut self.g, values);
        for (gk, &d) in g.iter_mut().zip(free.global()) {
            *gk = self.g[d as usize];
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
}
