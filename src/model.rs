//! Element sets and the model: exactly the effects a scene asked for.
//!
//! An [`ElementSet<E>`] is a homogeneous group — one element type, one
//! tight loop — with its connectivity (which global DOFs each element reads,
//! in the element's local order). Sets are erased behind the object-safe
//! [`ElementGroup`] and collected in a [`Model`]: a model is the list of the
//! groups present, so an effect a scene does not name costs nothing.

use monolayer_elements::{Element, EvalPath, MAX_DOFS};
use std::any::Any;
use std::ops::Range;

/// A homogeneous set of elements with their global DOFs.
#[derive(Clone, Debug)]
pub struct ElementSet<E> {
    name: String,
    elements: Vec<E>,
    dofs: Vec<u32>,
    dof_offsets: Vec<u32>,
    pair_offsets: Vec<u32>,
}

/// A malformed element set: the connectivity does not fit the element.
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
}

impl<E: Element> ElementSet<E> {
    /// An empty set named `name` (used in reports: "nodal bars", …).
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            elements: Vec::new(),
            dofs: Vec::new(),
            dof_offsets: vec![0],
            pair_offsets: vec![0],
        }
    }

    /// Adds an element reading the global DOFs `dofs` (local order).
    pub fn push(&mut self, element: E, dofs: &[usize]) -> Result<(), ConnectivityError> {
        let n = element.ndofs();
        let index = self.elements.len();
        if n != dofs.len() || n > MAX_DOFS {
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

    /// The elements.
    pub fn elements(&self) -> &[E] {
        &self.elements
    }

    /// Mutable access to the elements (parameters, history); the
    /// connectivity cannot change through it.
    pub fn elements_mut(&mut self) -> &mut [E] {
        &mut self.elements
    }
}

/// An object-safe view of an element set: what the assembler needs.
pub trait ElementGroup: Send + Sync {
    /// The set's name.
    fn name(&self) -> &str;

    /// Number of elements.
    fn len(&self) -> usize;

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

    /// The set as `Any`, to recover its element type ([`Model::set`]).
    fn as_any(&self) -> &dyn Any;

    /// The set as mutable `Any` ([`Model::set_mut`]).
    fn as_any_mut(&mut self) -> &mut dyn Any;

    /// Commits the converged global state `u` to every element (history
    /// moves forward; see [`Element::commit`]).
    fn commit(&mut self, u: &[f64]);

    /// Sets the time step of every element.
    fn set_time_step(&mut self, dt: f64);

    /// Assembles the elements in `range`: returns their energy, adds their
    /// residuals into the global `g`, and — if `tangent` is given as
    /// `(values, scatter)` — adds each local pair `(a ≤ b)` of their
    /// tangents into `values[scatter[pair]]` (skipping `u32::MAX`).
    fn assemble(
        &self,
        u: &[f64],
        path: EvalPath,
        range: Range<usize>,
        g: &mut [f64],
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

    #[inline]
    fn dofs(&self, k: usize) -> &[u32] {
        &self.dofs[self.dof_offsets[k] as usize..self.dof_offsets[k + 1] as usize]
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

    fn energy(&self, u: &[f64], range: Range<usize>) -> f64 {
        let mut local = [0.0; MAX_DOFS];
        let mut w = 0.0;
        for k in range {
            let dofs = self.dofs(k);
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
        mut tangent: Option<(&mut [f64], &[u32])>,
    ) -> f64 {
        let mut local = [0.0; MAX_DOFS];
        let mut gl = [0.0; MAX_DOFS];
        let mut hl = [0.0; MAX_DOFS * MAX_DOFS];
        let mut w = 0.0;
        for k in range {
            let dofs = self.dofs(k);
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

/// A model: the element groups over one global DOF space.
#[derive(Default)]
pub struct Model {
    ndofs: usize,
    groups: Vec<Box<dyn ElementGroup>>,
}

impl Model {
    /// An empty model over `ndofs` global DOFs.
    pub fn new(ndofs: usize) -> Self {
        Self {
            ndofs,
            groups: Vec::new(),
        }
    }

    /// Adds a group (an empty set is skipped: it would cost a loop for
    /// nothing). Fails if an element reads a DOF beyond `ndofs`.
    pub fn add<E: Element + 'static>(
        &mut self,
        set: ElementSet<E>,
    ) -> Result<&mut Self, ConnectivityError> {
        if let Some(&max) = set.dofs.iter().max()
            && max as usize >= self.ndofs
        {
            return Err(ConnectivityError::OutOfRange {
                set: set.name,
                dof: max as usize,
                ndofs: self.ndofs,
            });
        }
        if !set.elements.is_empty() {
            self.groups.push(Box::new(set));
        }
        Ok(self)
    }

    /// Number of global DOFs.
    pub fn ndofs(&self) -> usize {
        self.ndofs
    }

    /// The groups present.
    pub fn groups(&self) -> &[Box<dyn ElementGroup>] {
        &self.groups
    }

    /// Total number of elements.
    pub fn n_elements(&self) -> usize {
        self.groups.iter().map(|g| g.len()).sum()
    }

    /// The set named `name` with element type `E`, if present.
    pub fn set<E: Element + 'static>(&self, name: &str) -> Option<&ElementSet<E>> {
        self.groups
            .iter()
            .find(|g| g.name() == name)?
            .as_any()
            .downcast_ref()
    }

    /// Mutable access to the set named `name` with element type `E`.
    pub fn set_mut<E: Element + 'static>(&mut self, name: &str) -> Option<&mut ElementSet<E>> {
        self.groups
            .iter_mut()
            .find(|g| g.name() == name)?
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

    /// Energy of every group, by name.
    pub fn energies(&self, u: &[f64]) -> Vec<(String, f64)> {
        self.groups
            .iter()
            .map(|g| (g.name().to_string(), g.energy(u, 0..g.len())))
            .collect()
    }
}
