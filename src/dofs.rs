//! Global DOF numbering and prescribed-value constraints.
//!
//! Nodal DOFs come first (`2 i + c` for node `i`, component `c`), extra
//! DOFs (a relaxed vertex's ξ, …) after them. A constrained DOF keeps the
//! value it has in the state vector; the solver moves only free DOFs, in the
//! order of [`FreeDofs`].

/// The global DOF layout: `2 n_nodes` nodal DOFs, then extra DOFs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct DofMap {
    n_nodes: usize,
    n_extra: usize,
}

impl DofMap {
    /// A layout with `n_nodes` nodes and no extra DOFs.
    pub fn new(n_nodes: usize) -> Self {
        Self {
            n_nodes,
            n_extra: 0,
        }
    }

    /// The global DOF of node `i`, component `c` (0 = x, 1 = y).
    #[inline]
    pub fn node(&self, i: usize, c: usize) -> usize {
        debug_assert!(i < self.n_nodes && c < 2);
        2 * i + c
    }

    /// Reserves `k` extra DOFs and returns the first.
    pub fn add_extra(&mut self, k: usize) -> usize {
        let first = 2 * self.n_nodes + self.n_extra;
        self.n_extra += k;
        first
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }

    /// Total number of DOFs.
    pub fn len(&self) -> usize {
        2 * self.n_nodes + self.n_extra
    }

    /// Whether there are no DOFs at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Which DOFs are prescribed (Dirichlet). Their values live in the state
/// vector; set them there before solving.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Constraints {
    fixed: Vec<bool>,
}

impl Constraints {
    /// No DOF of `n` is constrained.
    pub fn none(n: usize) -> Self {
        Self {
            fixed: vec![false; n],
        }
    }

    /// Prescribes DOF `d`.
    ///
    /// # Panics
    /// If `d ≥ self.len()`. (A justified exception: DOF numbers come from
    /// the code that laid the DOFs out — `Tissue`, `DofMap` — never from
    /// input; a wrong one is a bug to surface, not a condition to report.)
    pub fn fix(&mut self, d: usize) {
        self.fixed[d] = true;
    }

    /// Prescribes both components of node `i`.
    pub fn fix_node(&mut self, i: usize) {
        self.fix(2 * i);
        self.fix(2 * i + 1);
    }

    /// Whether DOF `d` is prescribed (`false` beyond the DOFs covered).
    pub fn is_fixed(&self, d: usize) -> bool {
        self.fixed.get(d).copied().unwrap_or(false)
    }

    /// Number of DOFs covered.
    pub fn len(&self) -> usize {
        self.fixed.len()
    }

    /// Whether no DOF is covered.
    pub fn is_empty(&self) -> bool {
        self.fixed.is_empty()
    }

    /// The prescribed DOFs.
    pub fn fixed_dofs(&self) -> impl Iterator<Item = usize> + '_ {
        self.fixed
            .iter()
            .enumerate()
            .filter_map(|(d, &f)| f.then_some(d))
    }
}

/// Numbering of the free DOFs: `free[k]` is the global DOF of unknown `k`;
/// `index[d]` is the unknown of global DOF `d` or [`FreeDofs::FIXED`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FreeDofs {
    free: Vec<u32>,
    index: Vec<u32>,
}

impl FreeDofs {
    /// Marker of a prescribed DOF in [`FreeDofs::index`].
    pub const FIXED: u32 = u32::MAX;

    /// The free DOFs of `c`, in global order.
    pub fn new(c: &Constraints) -> Self {
        let mut free = Vec::with_capacity(c.len());
        let mut index = vec![Self::FIXED; c.len()];
        for (d, slot) in index.iter_mut().enumerate() {
            if !c.is_fixed(d) {
                *slot = free.len() as u32;
                free.push(d as u32);
            }
        }
        Self { free, index }
    }

    /// Number of unknowns.
    pub fn len(&self) -> usize {
        self.free.len()
    }

    /// Whether there are no unknowns.
    pub fn is_empty(&self) -> bool {
        self.free.is_empty()
    }

    /// The unknown of global DOF `d`, if free.
    ///
    /// # Panics
    /// If `d` is beyond the DOFs numbered: element DOFs are range-checked
    /// when a set joins a model ([`crate::model::Model::add`]) and the
    /// assembler checks the constraints cover the model, so on the
    /// assembly path this cannot happen (kept as indexing: it is the
    /// innermost loop of the pattern analysis).
    #[inline]
    pub fn index(&self, d: usize) -> Option<usize> {
        let k = self.index[d];
        (k != Self::FIXED).then_some(k as usize)
    }

    /// Global DOFs of the unknowns.
    pub fn global(&self) -> &[u32] {
        &self.free
    }

    /// Copies the free entries of the global vector `u` into `x`.
    pub fn gather(&self, u: &[f64], x: &mut [f64]) {
        for (xk, &d) in x.iter_mut().zip(&self.free) {
            *xk = u[d as usize];
        }
    }

    /// Writes `x` into the free entries of the global vector `u`.
    pub fn scatter(&self, x: &[f64], u: &mut [f64]) {
        for (&xk, &d) in x.iter().zip(&self.free) {
            u[d as usize] = xk;
        }
    }
}
