//! Global DOF numbering and prescribed-value constraints, in any dimension.
//!
//! Nodes come first, `dim` DOFs each (node `i`, component `c` is DOF
//! `dim · i + c`), extra DOFs (a relaxed vertex's ξ, …) after them. The
//! dimension is one number in one place: elements give their connectivity
//! by node ([`DofMap::expand`], [`crate::model::ElementSet::push_nodes`])
//! and constraints fix nodes and components ([`Constraints::fix_node`]),
//! so nothing outside this module computes `dim · i + c`.
//!
//! A constrained DOF is either *held* ([`Constraints::fix`]: it keeps the
//! value it has in the state handed to a solve) or *prescribed*
//! ([`Constraints::prescribe`]: the solve first writes the value into the
//! state). The solver moves only free DOFs, in the order of [`FreeDofs`].

use std::ops::Range;

/// The global DOF layout: `dim · n_nodes` nodal DOFs, then extra DOFs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct DofMap {
    dim: usize,
    n_nodes: usize,
    n_extra: usize,
}

impl DofMap {
    /// A layout of `n_nodes` nodes with `dim ≥ 1` DOFs each and no extra
    /// DOFs.
    ///
    /// # Panics
    /// If `dim == 0` (a programming error: a node has at least one DOF).
    pub fn new(dim: usize, n_nodes: usize) -> Self {
        assert!(dim >= 1, "a node has at least one DOF");
        Self {
            dim,
            n_nodes,
            n_extra: 0,
        }
    }

    /// Nodes in the plane (2 DOFs each).
    pub fn planar(n_nodes: usize) -> Self {
        Self::new(2, n_nodes)
    }

    /// Nodes in space (3 DOFs each).
    pub fn spatial(n_nodes: usize) -> Self {
        Self::new(3, n_nodes)
    }

    /// DOFs per node.
    #[inline]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The global DOF of node `i`, component `c`.
    ///
    /// # Panics
    /// If `i` or `c` is out of range (the node or component does not exist).
    #[inline]
    pub fn node(&self, i: usize, c: usize) -> usize {
        assert!(
            i < self.n_nodes && c < self.dim,
            "node {i} component {c} does not exist ({} nodes, {} DOFs each)",
            self.n_nodes,
            self.dim
        );
        self.dim * i + c
    }

    /// The global DOFs of node `i`.
    ///
    /// # Panics
    /// If node `i` does not exist.
    #[inline]
    pub fn node_dofs(&self, i: usize) -> Range<usize> {
        let first = self.node(i, 0);
        first..first + self.dim
    }

    /// The node and component of global DOF `d`, if it is a nodal DOF.
    pub fn node_of(&self, d: usize) -> Option<(usize, usize)> {
        (d < self.dim * self.n_nodes).then(|| (d / self.dim, d % self.dim))
    }

    /// Reserves `k` extra DOFs and returns the first.
    pub fn add_extra(&mut self, k: usize) -> usize {
        let first = self.len();
        self.n_extra += k;
        first
    }

    /// Appends the global DOFs of an element that reads the nodes `nodes`
    /// (all components, in order) and then the extra DOFs `extra` to
    /// `out`.
    ///
    /// # Panics
    /// If a node or an extra DOF does not exist.
    pub fn expand(&self, nodes: &[usize], extra: &[usize], out: &mut Vec<usize>) {
        for &i in nodes {
            out.extend(self.node_dofs(i));
        }
        for &d in extra {
            assert!(
                d >= self.dim * self.n_nodes && d < self.len(),
                "DOF {d} is not an extra DOF of this layout"
            );
            out.push(d);
        }
    }

    /// The state vector of node positions `points` (one `dim`-array each),
    /// extra DOFs set to `extra`.
    ///
    /// # Panics
    /// If `points` is not one position per node.
    pub fn state<const D: usize>(&self, points: &[[f64; D]], extra: f64) -> Vec<f64> {
        assert!(
            D == self.dim && points.len() == self.n_nodes,
            "{} points of dimension {D} for {} nodes of dimension {}",
            points.len(),
            self.n_nodes,
            self.dim
        );
        let mut u: Vec<f64> = points.iter().flatten().copied().collect();
        u.resize(self.len(), extra);
        u
    }

    /// The position of node `i` in the state `u`.
    ///
    /// # Panics
    /// If `D` is not the layout's dimension or node `i` does not exist.
    #[inline]
    pub fn position<const D: usize>(&self, u: &[f64], i: usize) -> [f64; D] {
        assert_eq!(
            D, self.dim,
            "a point of dimension {D} in a layout of {}",
            self.dim
        );
        let first = self.node(i, 0);
        std::array::from_fn(|c| u[first + c])
    }

    /// The diagonal of the bounding box of the nodes at `u` (0 without
    /// nodes): the model's size wherever it lies, for steps and scales
    /// that must not depend on the origin.
    pub fn extent(&self, u: &[f64]) -> f64 {
        let mut spread = 0.0;
        for c in 0..self.dim() {
            let (lo, hi) = (0..self.n_nodes())
                .map(|i| u[self.node(i, c)])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                    (l.min(x), h.max(x))
                });
            if hi >= lo {
                spread += (hi - lo) * (hi - lo);
            }
        }
        spread.sqrt()
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }

    /// Number of extra DOFs.
    pub fn n_extra(&self) -> usize {
        self.n_extra
    }

    /// Total number of DOFs.
    pub fn len(&self) -> usize {
        self.dim * self.n_nodes + self.n_extra
    }

    /// Whether there are no DOFs at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// No DOF constrained (start a constraint set from here).
    pub fn constraints(&self) -> Constraints {
        Constraints::new(self)
    }
}

/// Which DOFs are constrained, and to what: held where the state has them
/// ([`Constraints::fix`]) or prescribed to a value
/// ([`Constraints::prescribe`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Constraints {
    dofs: DofMap,
    state: Vec<Dof>,
}

/// What a DOF is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Dof {
    Free,
    Held,
    Prescribed(f64),
}

impl Constraints {
    /// No DOF of `dofs` constrained.
    pub fn new(dofs: &DofMap) -> Self {
        Self {
            dofs: *dofs,
            state: vec![Dof::Free; dofs.len()],
        }
    }

    /// The layout constrained.
    pub fn dofs(&self) -> &DofMap {
        &self.dofs
    }

    fn slot(&mut self, d: usize) -> &mut Dof {
        let n = self.state.len();
        self.state
            .get_mut(d)
            .unwrap_or_else(|| panic!("DOF {d} does not exist ({n} DOFs)"))
    }

    /// Holds DOF `d` at the value the state has when solving.
    ///
    /// # Panics
    /// If `d ≥ self.len()`. (A justified exception: DOF numbers come from
    /// the code that laid the DOFs out — `Tissue`, `DofMap` — never from
    /// input; a wrong one is a bug to surface, not a condition to report.)
    pub fn fix(&mut self, d: usize) {
        *self.slot(d) = Dof::Held;
    }

    /// Prescribes DOF `d` to `value`: a solve writes it into the state first.
    ///
    /// # Panics
    /// As [`Constraints::fix`].
    pub fn prescribe(&mut self, d: usize, value: f64) {
        *self.slot(d) = Dof::Prescribed(value);
    }

    /// Holds every component of node `i`.
    ///
    /// # Panics
    /// If node `i` does not exist.
    pub fn fix_node(&mut self, i: usize) {
        for d in self.dofs.node_dofs(i) {
            self.fix(d);
        }
    }

    /// Holds component `c` of node `i`.
    ///
    /// # Panics
    /// If the node or component does not exist.
    pub fn fix_component(&mut self, i: usize, c: usize) {
        let d = self.dofs.node(i, c);
        self.fix(d);
    }

    /// Prescribes node `i` to the position `x` (one value per component).
    ///
    /// # Panics
    /// If node `i` does not exist or `x` has another length than the
    /// dimension.
    pub fn prescribe_node(&mut self, i: usize, x: &[f64]) {
        assert_eq!(x.len(), self.dofs.dim(), "one value per component");
        for (d, &v) in self.dofs.node_dofs(i).zip(x) {
            self.prescribe(d, v);
        }
    }

    /// Whether DOF `d` is constrained (`false` beyond the DOFs covered).
    pub fn is_fixed(&self, d: usize) -> bool {
        self.state.get(d).is_some_and(|s| *s != Dof::Free)
    }

    /// Whether any component of node `i` is constrained.
    pub fn is_node_constrained(&self, i: usize) -> bool {
        self.dofs.node_dofs(i).any(|d| self.is_fixed(d))
    }

    /// The value DOF `d` is prescribed to (`None` if free or held).
    pub fn prescribed(&self, d: usize) -> Option<f64> {
        match self.state.get(d) {
            Some(Dof::Prescribed(v)) => Some(*v),
            _ => None,
        }
    }

    /// Writes every prescribed value into the state `u`.
    pub fn apply(&self, u: &mut [f64]) {
        for (x, s) in u.iter_mut().zip(&self.state) {
            if let Dof::Prescribed(v) = s {
                *x = *v;
            }
        }
    }

    /// Changes the value of a DOF that is already constrained (held or
    /// prescribed); `false` (and no change) if it is free — a value change
    /// cannot alter which DOFs are unknowns.
    pub fn set_value(&mut self, d: usize, value: f64) -> bool {
        match self.state.get_mut(d) {
            Some(s) if *s != Dof::Free => {
                *s = Dof::Prescribed(value);
                true
            }
            _ => false,
        }
    }

    /// Number of DOFs covered.
    pub fn len(&self) -> usize {
        self.state.len()
    }

    /// Whether no DOF is covered.
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }

    /// The constrained DOFs, in ascending order.
    pub fn fixed_dofs(&self) -> impl Iterator<Item = usize> + '_ {
        self.state
            .iter()
            .enumerate()
            .filter_map(|(d, &s)| (s != Dof::Free).then_some(d))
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
        Self::where_(c.len(), |d| !c.is_fixed(d))
    }

    /// The DOFs `0..n` that `is_free` accepts, in global order.
    pub fn where_(n: usize, is_free: impl Fn(usize) -> bool) -> Self {
        let mut free = Vec::with_capacity(n);
        let mut index = vec![Self::FIXED; n];
        for (d, slot) in index.iter_mut().enumerate() {
            if is_free(d) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixing_a_node_in_space_fixes_exactly_its_three_dofs() {
        let dofs = DofMap::spatial(5);
        let mut c = dofs.constraints();
        c.fix_node(3);
        let fixed: Vec<usize> = c.fixed_dofs().collect();
        assert_eq!(fixed, vec![9, 10, 11]);
        assert_eq!(dofs.node_of(10), Some((3, 1)));
        let mut u = vec![0.0; dofs.len()];
        c.prescribe_node(1, &[1.0, 2.0, 3.0]);
        c.apply(&mut u);
        assert_eq!(&u[3..6], &[1.0, 2.0, 3.0]);
        assert!(!c.set_value(0, 1.0), "a free DOF cannot take a value");
        assert!(c.set_value(9, -1.0));
        assert_eq!(c.prescribed(9), Some(-1.0));
    }

    #[test]
    fn expand_lays_nodes_then_extras() {
        let mut dofs = DofMap::planar(3);
        let xi = dofs.add_extra(2);
        let mut out = Vec::new();
        dofs.expand(&[2, 0], &[xi, xi + 1], &mut out);
        assert_eq!(out, vec![4, 5, 0, 1, 6, 7]);
    }
}
