//! Element sets and the model: exactly the effects a scene asked for.
//!
//! An [`ElementSet<E>`] is a homogeneous group — one element type, one
//! tight loop — with its connectivity (which global DOFs each element reads,
//! in the element's local order), given by node through a [`DofMap`]
//! ([`ElementSet::push_nodes`]) or as raw DOFs ([`ElementSet::push`]). Sets
//! are erased behind the object-safe [`ElementGroup`] and collected in a
//! [`Model`]: a model is the list of the groups present, so an effect a
//! scene does not name costs nothing. [`Model::add`] hands back a typed
//! [`SetHandle`] — the only way to reach the set again, without names or
//! downcasts that could fail at run time.

use crate::dofs::DofMap;
use monolayer_elements::{
    Element, EvalPath, MAX_DOFS, Param, SensitivityError, StateError, StateReader,
};
use std::any::Any;
use std::marker::PhantomData;
use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};

mod sensitivity;

/// A homogeneous set of elements with their global DOFs.
#[derive(Clone, Debug)]
pub struct ElementSet<E> {
    name: String,
    layout: Option<DofMap>,
    elements: Vec<E>,
    dofs: Vec<u32>,
    dof_offsets: Vec<u32>,
    pair_offsets: Vec<u32>,
}

/// One element set's saved parameters and history ([`Model::save_state`]).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "simulator", derive(serde::Serialize, serde::Deserialize))]
pub struct SetState {
    /// The set's name.
    pub name: String,
    /// Its element count.
    pub elements: usize,
    /// Every element's numbers, in order.
    pub values: Vec<f64>,
}

/// A saved state that does not fit the model it is restored into.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StateMismatch {
    /// Another number of sets.
    #[error("the saved state has {saved} element sets, the model {model}")]
    Sets {
        /// Sets saved.
        saved: usize,
        /// Sets of the model.
        model: usize,
    },
    /// A set of another name or size.
    #[error("saved set {saved} where the model has {model}")]
    Set {
        /// The saved set.
        saved: String,
        /// The model's.
        model: String,
    },
    /// An element's numbers do not fit it.
    #[error("set {set}, element {element}: {source}")]
    Element {
        /// The set.
        set: String,
        /// The element (its count: numbers left over at the end).
        element: usize,
        /// What did not fit.
        source: StateError,
    },
}

/// A malformed element set or model: the connectivity does not fit.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ConnectivityError {
    /// The number of global DOFs given differs from the element's `ndofs()`.
    #[error(
        "element {index} of set '{set}' reads {expected} local DOFs but {given} global DOFs were given"
    )]
    WrongLength {
        /// The set.
        set: String,
        /// The element's position in the set.
        index: usize,
        /// `ndofs()` of the element.
        expected: usize,
        /// Number of global DOFs given.
        given: usize,
    },
    /// An element reads more local DOFs than the assembler's buffers hold.
    #[error(
        "element {index} of set '{set}' reads {ndofs} local DOFs, more than the limit MAX_DOFS = {max}"
    )]
    TooManyDofs {
        /// The set.
        set: String,
        /// The element's position in the set.
        index: usize,
        /// `ndofs()` of the element.
        ndofs: usize,
        /// The limit ([`MAX_DOFS`]).
        max: usize,
    },
    /// A global DOF appears twice in one element.
    #[error("element {index} of set '{set}' reads global DOF {dof} twice")]
    Repeated {
        /// The set.
        set: String,
        /// The element's position in the set.
        index: usize,
        /// The repeated DOF.
        dof: usize,
    },
    /// Constraints over another number of DOFs than the model's.
    #[error("the model has {model} DOFs but the constraints cover {constraints}")]
    SizeMismatch {
        /// The model's DOF count.
        model: usize,
        /// The constraints' DOF count.
        constraints: usize,
    },
    /// A global DOF beyond the model's DOF count.
    #[error("set '{set}' reads global DOF {dof} but the model has {ndofs} DOFs")]
    OutOfRange {
        /// The set.
        set: String,
        /// The offending DOF.
        dof: usize,
        /// The model's DOF count.
        ndofs: usize,
    },
    /// An element names a node (or extra DOF) its layout does not have.
    #[error("element {index} of set '{set}' names {what} {item}, but the layout has {count}")]
    NoSuchNode {
        /// The set.
        set: String,
        /// The element's position in the set.
        index: usize,
        /// `"node"` or `"extra DOF"`.
        what: &'static str,
        /// The node or DOF named.
        item: usize,
        /// How many the layout has.
        count: usize,
    },
    /// A set laid out by node on another DOF layout than the model's.
    #[error(
        "set '{set}' was laid out for {set_nodes} nodes of {set_dim} DOFs, the model has {model_nodes} of {model_dim}"
    )]
    LayoutMismatch {
        /// The set.
        set: String,
        /// The set's DOFs per node.
        set_dim: usize,
        /// The set's nodes.
        set_nodes: usize,
        /// The model's DOFs per node.
        model_dim: usize,
        /// The model's nodes.
        model_nodes: usize,
    },
    /// Two sets of one model share a name.
    #[error("the model already has a set named '{0}'")]
    DuplicateName(String),
}

impl<E: Element> ElementSet<E> {
    /// An empty set named `name` (used in reports and outputs: "nodal
    /// bars", …), connected by raw global DOFs ([`ElementSet::push`]).
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            layout: None,
            elements: Vec::new(),
            dofs: Vec::new(),
            dof_offsets: vec![0],
            pair_offsets: vec![0],
        }
    }

    /// An empty set named `name` whose elements are connected by node on
    /// the layout `dofs` ([`ElementSet::push_nodes`]); a model accepts it
    /// only over the same layout.
    pub fn on(name: impl Into<String>, dofs: &DofMap) -> Self {
        Self {
            layout: Some(*dofs),
            ..Self::new(name)
        }
    }

    /// The set's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Adds an element reading the global DOFs `dofs` (local order).
    pub fn push(&mut self, element: E, dofs: &[usize]) -> Result<(), ConnectivityError> {
        let n = element.ndofs();
        let index = self.elements.len();
        if n > MAX_DOFS {
            return Err(ConnectivityError::TooManyDofs {
                set: self.name.clone(),
                index,
                ndofs: n,
                max: MAX_DOFS,
            });
        }
        if n != dofs.len() {
            return Err(ConnectivityError::WrongLength {
                set: self.name.clone(),
                index,
                expected: n,
                given: dofs.len(),
            });
        }
        for (a, &d) in dofs.iter().enumerate() {
            if dofs[..a].contains(&d) {
                return Err(ConnectivityError::Repeated {
                    set: self.name.clone(),
                    index,
                    dof: d,
                });
            }
        }
        self.dofs.extend(dofs.iter().map(|&d| d as u32));
        self.dof_offsets.push(self.dofs.len() as u32);
        let pairs = self.pair_offsets[index] + (n * (n + 1) / 2) as u32;
        self.pair_offsets.push(pairs);
        self.elements.push(element);
        Ok(())
    }

    /// Adds an element reading every component of the nodes `nodes`, then
    /// the extra DOFs `extra` (a relaxed vertex's ξ), in that local order —
    /// the layout given to [`ElementSet::on`] expands them (a set made by
    /// [`ElementSet::new`] takes the layout `dofs`).
    pub fn push_nodes(
        &mut self,
        element: E,
        dofs: &DofMap,
        nodes: &[usize],
        extra: &[usize],
    ) -> Result<(), ConnectivityError> {
        let layout = *self.layout.get_or_insert(*dofs);
        let index = self.elements.len();
        let missing = |what, item, count| ConnectivityError::NoSuchNode {
            set: self.name.clone(),
            index,
            what,
            item,
            count,
        };
        if let Some(&i) = nodes.iter().find(|&&i| i >= layout.n_nodes()) {
            return Err(missing("node", i, layout.n_nodes()));
        }
        let first_extra = layout.dim() * layout.n_nodes();
        if let Some(&d) = extra
            .iter()
            .find(|&&d| d < first_extra || d >= layout.len())
        {
            return Err(missing("extra DOF", d, layout.n_extra()));
        }
        let mut global = Vec::with_capacity(layout.dim() * nodes.len() + extra.len());
        layout.expand(nodes, extra, &mut global);
        self.push(element, &global)
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.elements.len()
    }

    /// Whether the set has no element.
    pub fn is_empty(&self) -> bool {
        self.elements.is_empty()
    }

    /// The elements.
    pub fn elements(&self) -> &[E] {
        &self.elements
    }

    /// Mutable access to the elements (parameters, history); the
    /// connectivity cannot change through it.
    pub fn elements_mut(&mut self) -> &mut [E] {
        &mut self.elements
    }

    /// The global DOFs of element `k`, in local order.
    pub fn element_dofs(&self, k: usize) -> &[u32] {
        &self.dofs[self.dof_offsets[k] as usize..self.dof_offsets[k + 1] as usize]
    }

    /// The element `k`'s local DOF values gathered from the global state
    /// `u` into `local` (at least `ndofs` long); returns them.
    pub fn gather<'a>(&self, k: usize, u: &[f64], local: &'a mut [f64]) -> &'a [f64] {
        gather(self.element_dofs(k), u, local)
    }
}

/// An object-safe view of an element set: what the assembler needs.
pub trait ElementGroup: Send + Sync {
    /// The set's name.
    fn name(&self) -> &str;

    /// Number of elements.
    fn len(&self) -> usize;

    /// Whether its elements are external loads ([`Element::IS_LOAD`]).
    fn is_load(&self) -> bool;

    /// Whether the set is empty.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Global DOFs of element `k`, in local order.
    fn dofs(&self, k: usize) -> &[u32];

    /// Offset of element `k`'s local pairs `(a ≤ b)` in a scatter map laid
    /// out element after element; `pair_offset(len())` is the total.
    fn pair_offset(&self, k: usize) -> usize;

    /// Total energy of the elements in `range`.
    fn energy(&self, u: &[f64], range: Range<usize>) -> f64;

    /// The set as `Any`, to recover its element type through a
    /// [`SetHandle`].
    fn as_any(&self) -> &dyn Any;

    /// The set as mutable `Any`.
    fn as_any_mut(&mut self) -> &mut dyn Any;

    /// Commits the converged global state `u` to every element (history
    /// moves forward; see [`Element::commit`]).
    fn commit(&mut self, u: &[f64]);

    /// Sets the time step of every element.
    fn set_time_step(&mut self, dt: f64);

    /// Every element's parameters and history, one after the other (see
    /// [`Element::save_state`]).
    fn save_state(&self) -> Vec<f64>;

    /// Puts back what [`ElementGroup::save_state`] wrote: element `k`
    /// fails with its error.
    fn restore_state(&mut self, saved: &[f64]) -> Result<(), (usize, StateError)>;

    /// History values of every element, one after the other (see
    /// [`Element::history_len`]): the length of a history tangent.
    fn history_len(&self) -> usize;

    /// Adds every element's residual derivative along a parameter
    /// direction ([`Element::residual_sensitivity`]: `param`, when the set
    /// carries it, and the history tangent `history_dot`, laid out as
    /// [`ElementGroup::history_len`] says, or empty for none) into the
    /// global `g_dot`; returns the energy's derivative. The first element
    /// that gives none fails with its error.
    fn residual_sensitivity(
        &self,
        u: &[f64],
        param: Option<Param<'_>>,
        history_dot: &[f64],
        g_dot: &mut [f64],
    ) -> Result<f64, SensitivityError>;

    /// Every element's next history tangent ([`Element::history_sensitivity`])
    /// at `u` along `u_dot`, `param` and `history_dot`, into `out` (resized
    /// to [`ElementGroup::history_len`]).
    fn history_sensitivity(
        &self,
        u: &[f64],
        u_dot: &[f64],
        param: Option<Param<'_>>,
        history_dot: &[f64],
        out: &mut Vec<f64>,
    ) -> Result<(), SensitivityError>;

    /// Adds `H v` into `out` at the DOFs `rows` marks (constrained ones
    /// too): each element's tangent times its part of `v`, for the
    /// elements that read such a DOF only.
    fn tangent_times(&self, u: &[f64], v: &[f64], rows: &[bool], out: &mut [f64]);

    /// Assembles the elements in `range`: returns their energy, adds their
    /// residuals into the global `g` and, if `gross` is given, the
    /// magnitudes `|g_e|` of their contributions into it (the scale
    /// round-off in `g` is relative to); if `tangent` is given as
    /// `(values, scatter)`, adds each local pair `(a ≤ b)` of their
    /// tangents into `values[scatter[pair]]` (skipping `u32::MAX`).
    fn assemble(
        &self,
        u: &[f64],
        path: EvalPath,
        range: Range<usize>,
        g: &mut [f64],
        gross: Option<&mut [f64]>,
        tangent: Option<(&mut [f64], &[u32])>,
    ) -> f64;
}

impl<E: Element + 'static> ElementGroup for ElementSet<E> {
    fn name(&self) -> &str {
        &self.name
    }

    fn len(&self) -> usize {
        self.elements.len()
    }

    fn is_load(&self) -> bool {
        E::IS_LOAD
    }

    #[inline]
    fn dofs(&self, k: usize) -> &[u32] {
        self.element_dofs(k)
    }

    fn pair_offset(&self, k: usize) -> usize {
        self.pair_offsets[k] as usize
    }

    fn as_any(&self) -> &dyn Any {
        self
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }

    fn commit(&mut self, u: &[f64]) {
        let mut local = [0.0; MAX_DOFS];
        for k in 0..self.elements.len() {
            let (lo, hi) = (
                self.dof_offsets[k] as usize,
                self.dof_offsets[k + 1] as usize,
            );
            let local = gather(&self.dofs[lo..hi], u, &mut local);
            self.elements[k].commit(local);
        }
    }

    fn set_time_step(&mut self, dt: f64) {
        self.elements.iter_mut().for_each(|e| e.set_time_step(dt));
    }

    fn save_state(&self) -> Vec<f64> {
        let mut out = Vec::new();
        self.elements.iter().for_each(|e| e.save_state(&mut out));
        out
    }

    fn restore_state(&mut self, saved: &[f64]) -> Result<(), (usize, StateError)> {
        let mut from = StateReader::new(saved);
        for (k, e) in self.elements.iter_mut().enumerate() {
            e.restore_state(&mut from).map_err(|err| (k, err))?;
        }
        match from.remaining() {
            0 => Ok(()),
            _ => Err((self.elements.len(), StateError::Short { what: "end" })),
        }
    }

    fn history_len(&self) -> usize {
        self.history_len_of()
    }

    fn residual_sensitivity(
        &self,
        u: &[f64],
        param: Option<Param<'_>>,
        history_dot: &[f64],
        g_dot: &mut [f64],
    ) -> Result<f64, SensitivityError> {
        self.residual_sensitivity_of(u, param, history_dot, g_dot)
    }

    fn history_sensitivity(
        &self,
        u: &[f64],
        u_dot: &[f64],
        param: Option<Param<'_>>,
        history_dot: &[f64],
        out: &mut Vec<f64>,
    ) -> Result<(), SensitivityError> {
        self.history_sensitivity_of(u, u_dot, param, history_dot, out)
    }

    fn tangent_times(&self, u: &[f64], v: &[f64], rows: &[bool], out: &mut [f64]) {
        self.tangent_times_of(u, v, rows, out)
    }

    fn energy(&self, u: &[f64], range: Range<usize>) -> f64 {
        let mut local = [0.0; MAX_DOFS];
        let mut w = 0.0;
        for k in range {
            let dofs = self.element_dofs(k);
            w += self.elements[k].energy(gather(dofs, u, &mut local));
        }
        w
    }

    fn assemble(
        &self,
        u: &[f64],
        path: EvalPath,
        range: Range<usize>,
        g: &mut [f64],
        mut gross: Option<&mut [f64]>,
        mut tangent: Option<(&mut [f64], &[u32])>,
    ) -> f64 {
        let mut local = [0.0; MAX_DOFS];
        let mut gl = [0.0; MAX_DOFS];
        let mut hl = [0.0; MAX_DOFS * MAX_DOFS];
        let mut w = 0.0;
        for k in range {
            let dofs = self.element_dofs(k);
            let n = dofs.len();
            gather(dofs, u, &mut local);
            let e = &self.elements[k];
            let residual_only = match (&tangent, path) {
                (None, EvalPath::Fast) => e.evaluate_residual(&local[..n], &mut gl[..n]),
                _ => None,
            };
            w += match residual_only {
                Some(w) => w,
                None => e.evaluate(path, &local[..n], &mut gl[..n], &mut hl[..n * n]),
            };
            for (&d, &ga) in dofs.iter().zip(&gl[..n]) {
                g[d as usize] += ga;
            }
            if let Some(s) = gross.as_deref_mut() {
                for (&d, &ga) in dofs.iter().zip(&gl[..n]) {
                    s[d as usize] += ga.abs();
                }
            }
            if let Some((values, scatter)) = tangent.as_mut() {
                let mut pos = scatter[self.pair_offsets[k] as usize..].iter();
                for a in 0..n {
                    let row = &hl[a * n..a * n + n];
                    for &hab in &row[a..] {
                        // The scatter map has one entry per pair by construction.
                        let p = *pos.next().unwrap_or(&u32::MAX);
                        if p != u32::MAX {
                            values[p as usize] += hab;
                        }
                    }
                }
            }
        }
        w
    }
}

/// Copies the global values of `dofs` into `local`; returns them.
#[inline]
fn gather<'a>(dofs: &[u32], u: &[f64], local: &'a mut [f64]) -> &'a [f64] {
    for (l, &d) in local.iter_mut().zip(dofs) {
        *l = u[d as usize];
    }
    &local[..dofs.len()]
}

/// The typed handle of a set in a [`Model`], returned by [`Model::add`]:
/// it reaches that set (with its element type) in that model, and only
/// there — a handle of another model is refused, so a stale handle after a
/// rebuild cannot reach a wrong set.
pub struct SetHandle<E> {
    model: u64,
    index: usize,
    _element: PhantomData<fn() -> E>,
}

impl<E> Clone for SetHandle<E> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<E> Copy for SetHandle<E> {}

impl<E> PartialEq for SetHandle<E> {
    fn eq(&self, other: &Self) -> bool {
        (self.model, self.index) == (other.model, other.index)
    }
}

impl<E> Eq for SetHandle<E> {}

impl<E> std::fmt::Debug for SetHandle<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SetHandle(model {}, set {})", self.model, self.index)
    }
}

impl<E> SetHandle<E> {
    /// The set's position among the model's groups.
    pub fn index(&self) -> usize {
        self.index
    }
}

/// A model: the element groups over one global DOF layout.
pub struct Model {
    id: u64,
    dofs: DofMap,
    groups: Vec<Box<dyn ElementGroup>>,
}

static NEXT_MODEL: AtomicU64 = AtomicU64::new(1);

impl Model {
    /// An empty model over the DOF layout `dofs`.
    pub fn new(dofs: DofMap) -> Self {
        Self {
            id: NEXT_MODEL.fetch_add(1, Ordering::Relaxed),
            dofs,
            groups: Vec::new(),
        }
    }

    /// Adds a set and returns its handle. Fails if an element reads a DOF
    /// beyond the layout, the set was laid out by node on another layout,
    /// or the model already has a set of that name.
    pub fn add<E: Element + 'static>(
        &mut self,
        set: ElementSet<E>,
    ) -> Result<SetHandle<E>, ConnectivityError> {
        if let Some(layout) = &set.layout
            && (layout.dim(), layout.n_nodes()) != (self.dofs.dim(), self.dofs.n_nodes())
        {
            return Err(ConnectivityError::LayoutMismatch {
                set: set.name,
                set_dim: layout.dim(),
                set_nodes: layout.n_nodes(),
                model_dim: self.dofs.dim(),
                model_nodes: self.dofs.n_nodes(),
            });
        }
        if let Some(&max) = set.dofs.iter().max()
            && max as usize >= self.ndofs()
        {
            return Err(ConnectivityError::OutOfRange {
                set: set.name,
                dof: max as usize,
                ndofs: self.ndofs(),
            });
        }
        if self.groups.iter().any(|g| g.name() == set.name) {
            return Err(ConnectivityError::DuplicateName(set.name));
        }
        self.groups.push(Box::new(set));
        Ok(SetHandle {
            model: self.id,
            index: self.groups.len() - 1,
            _element: PhantomData,
        })
    }

    /// The DOF layout.
    pub fn dofs(&self) -> &DofMap {
        &self.dofs
    }

    /// Number of global DOFs.
    pub fn ndofs(&self) -> usize {
        self.dofs.len()
    }

    /// The groups present.
    pub fn groups(&self) -> &[Box<dyn ElementGroup>] {
        &self.groups
    }

    /// Total number of elements.
    pub fn n_elements(&self) -> usize {
        self.groups.iter().map(|g| g.len()).sum()
    }

    /// The set of `handle`, or `None` if the handle belongs to another
    /// model.
    pub fn get<E: Element + 'static>(&self, handle: SetHandle<E>) -> Option<&ElementSet<E>> {
        if handle.model != self.id {
            return None;
        }
        self.groups.get(handle.index)?.as_any().downcast_ref()
    }

    /// Mutable access to the set of `handle`, or `None` if the handle
    /// belongs to another model.
    pub fn get_mut<E: Element + 'static>(
        &mut self,
        handle: SetHandle<E>,
    ) -> Option<&mut ElementSet<E>> {
        if handle.model != self.id {
            return None;
        }
        self.groups
            .get_mut(handle.index)?
            .as_any_mut()
            .downcast_mut()
    }

    /// Commits the converged state `u` to every element.
    pub fn commit(&mut self, u: &[f64]) {
        self.groups.iter_mut().for_each(|g| g.commit(u));
    }

    /// Sets the time step of every element.
    pub fn set_time_step(&mut self, dt: f64) {
        self.groups.iter_mut().for_each(|g| g.set_time_step(dt));
    }

    /// The parameters and history of every element, set by set — what a
    /// checkpoint saves ([`monolayer_elements::state`]); connectivity is
    /// not in it.
    pub fn save_state(&self) -> Vec<SetState> {
        self.groups
            .iter()
            .map(|g| SetState {
                name: g.name().to_string(),
                elements: g.len(),
                values: g.save_state(),
            })
            .collect()
    }

    /// Puts back a [`Model::save_state`] into this model, which must have
    /// the same sets (names, element counts, in order), as a model rebuilt
    /// on the same topology has. Errors name the first set that differs;
    /// the model is left partly restored then (rebuild it).
    pub fn restore_state(&mut self, saved: &[SetState]) -> Result<(), StateMismatch> {
        if saved.len() != self.groups.len() {
            return Err(StateMismatch::Sets {
                saved: saved.len(),
                model: self.groups.len(),
            });
        }
        for (g, s) in self.groups.iter_mut().zip(saved) {
            if g.name() != s.name || g.len() != s.elements {
                return Err(StateMismatch::Set {
                    saved: format!("{} ({} elements)", s.name, s.elements),
                    model: format!("{} ({} elements)", g.name(), g.len()),
                });
            }
            g.restore_state(&s.values)
                .map_err(|(element, source)| StateMismatch::Element {
                    set: s.name.clone(),
                    element,
                    source,
                })?;
        }
        Ok(())
    }

    /// Energy of every group, by name, in the order they were added.
    pub fn energies(&self, u: &[f64]) -> Vec<(String, f64)> {
        self.groups
            .iter()
            .map(|g| (g.name().to_string(), g.energy(u, 0..g.len())))
            .collect()
    }
}

impl<E: Element + 'static> std::ops::Index<SetHandle<E>> for Model {
    type Output = ElementSet<E>;

    /// # Panics
    /// If the handle belongs to another model (see [`Model::get`]).
    fn index(&self, handle: SetHandle<E>) -> &ElementSet<E> {
        self.get(handle)
            .unwrap_or_else(|| panic!("{handle:?} belongs to another model"))
    }
}

impl<E: Element + 'static> std::ops::IndexMut<SetHandle<E>> for Model {
    /// # Panics
    /// If the handle belongs to another model (see [`Model::get_mut`]).
    fn index_mut(&mut self, handle: SetHandle<E>) -> &mut ElementSet<E> {
        self.get_mut(handle)
            .unwrap_or_else(|| panic!("{handle:?} belongs to another model"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use monolayer_elements::law::Elastic;
    use monolayer_elements::{NodalBar, NodalLoad};

    #[test]
    fn a_handle_reaches_its_set_only_in_its_model() {
        let dofs = DofMap::planar(2);
        let mut a = Model::new(dofs);
        let mut b = Model::new(dofs);
        let mut bars = ElementSet::on("bars", &dofs);
        bars.push_nodes(NodalBar::new(Elastic::new(1.0, 1.0)), &dofs, &[0, 1], &[])
            .unwrap();
        let h = a.add(bars.clone()).unwrap();
        assert_eq!(a[h].len(), 1);
        assert!(b.get(h).is_none());
        let hb = b.add(bars).unwrap();
        assert_ne!(h, hb);
    }

    #[test]
    fn duplicate_names_wrong_layouts_and_large_elements_are_errors() {
        let dofs = DofMap::planar(3);
        let mut m = Model::new(dofs);
        m.add(ElementSet::<NodalLoad>::new("loads")).unwrap();
        let e = m.add(ElementSet::<NodalLoad>::new("loads")).unwrap_err();
        assert_eq!(e, ConnectivityError::DuplicateName("loads".into()));
        let other = DofMap::spatial(3);
        let e = m
            .add(ElementSet::<NodalLoad>::on("3d", &other))
            .unwrap_err();
        assert!(
            matches!(e, ConnectivityError::LayoutMismatch { set_dim: 3, .. }),
            "{e}"
        );
        let mut s = ElementSet::on("loads", &dofs);
        let e = s
            .push_nodes(NodalLoad::new([1.0, 0.0]), &dofs, &[3], &[])
            .unwrap_err();
        assert!(e.to_string().contains("node 3"), "{e}");
        // a 2D load on a 3D layout: 3 DOFs for a 2-DOF element
        let mut s = ElementSet::on("loads", &other);
        let e = s
            .push_nodes(NodalLoad::new([1.0, 0.0]), &other, &[0], &[])
            .unwrap_err();
        assert!(
            matches!(
                e,
                ConnectivityError::WrongLength {
                    expected: 2,
                    given: 3,
                    ..
                }
            ),
            "{e}"
        );
    }

    /// An element of 81 local DOFs is refused naming the limit.
    #[test]
    fn too_many_dofs_names_the_limit() {
        struct Big;
        impl Element for Big {
            fn name(&self) -> &'static str {
                "big"
            }
            fn ndofs(&self) -> usize {
                81
            }
            fn energy<S: monolayer_elements::Scalar>(&self, u: &[S]) -> S {
                u[0]
            }
        }
        let dofs: Vec<usize> = (0..81).collect();
        let e = ElementSet::new("big").push(Big, &dofs).unwrap_err();
        assert!(
            matches!(
                e,
                ConnectivityError::TooManyDofs {
                    ndofs: 81,
                    max: MAX_DOFS,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("MAX_DOFS = 64"), "{e}");
    }
}
