//! The element set of a tissue: exactly the effects asked for.

use super::plane::planar_points;
use super::spec::{
    Branch, Relaxed, TissueError, TissueLaw, TissueSpec, WoundPart, XI_BOUND_FACTOR, XI_MARGIN,
    sets,
};
use crate::dofs::{Constraints, DofMap};
use crate::model::{ElementSet, Model, SetHandle};
use crate::topology::Topology;
use monolayer_elements::{CellAreaN, MAX_DOFS, NodalBarN, Vertex, VertexBarN, Xi, XiPenalty};

/// The handles of the element sets a tissue's model holds, by role: one
/// set per branch of each network, the cell areas, the ξ-penalties. Set
/// by [`Tissue::build_model_at`] for the model it returns (a tissue and
/// its model go together).
#[derive(Clone, Debug, PartialEq)]
pub struct TissueSets<const D: usize = 2> {
    /// The nodal-bar sets, one per branch.
    pub nodal: Vec<SetHandle<NodalBarN<TissueLaw, D>>>,
    /// The vertex-bar sets, one per branch.
    pub vertex: Vec<SetHandle<VertexBarN<TissueLaw, D>>>,
    /// The cell-area penalties (one per cell with an area term), if any.
    pub area: Option<SetHandle<CellAreaN<D>>>,
    /// The ξ-penalties (one per relaxed vertex, in triangle order).
    pub xi: Option<SetHandle<XiPenalty>>,
}

impl<const D: usize> Default for TissueSets<D> {
    fn default() -> Self {
        Self {
            nodal: Vec::new(),
            vertex: Vec::new(),
            area: None,
            xi: None,
        }
    }
}

/// A tissue: nodes, their topology and the DOF layout. Its element model
/// ([`Tissue::build_model`]) is owned by whoever solves it.
///
/// In the plane (`D = 2`, the default) the topology is the filtered
/// Delaunay triangulation of the nodes. On a surface in space (`D = 3`,
/// a curved monolayer, MODEL.md §13) it is that of the nodes' 2D embedding
/// ([`mlle`](crate::topology::mlle): modified locally linear embedding), attached back to the 3D
/// nodes: bars act in ℝ³, vertices are interpolated in 3D triangles, a
/// cell's area is the norm of its ring's vector area.
pub struct Tissue<const D: usize = 2> {
    /// Initial node positions (node index = cell id).
    pub nodes: Vec<[f64; D]>,
    /// The filtered Delaunay topology.
    pub topology: Topology,
    /// DOF layout: node coordinates, then ξ of relaxed vertices.
    pub dofs: DofMap,
    /// Global DOF of `ξ1` of each triangle's vertex, if relaxed.
    pub xi_dof: Vec<Option<usize>>,
    /// Reference area `A_m0` of each node's cell (cell identity is the
    /// node: it keeps its reference area when its ring changes); NaN for a
    /// node that has not been a cell yet.
    pub area0: Vec<f64>,
    /// What was asked for.
    pub spec: TissueSpec,
    /// The handles of the sets of the model last built
    /// ([`Tissue::build_model_at`]).
    pub sets: TissueSets<D>,
    /// The points the topology was computed from: the nodes in the plane,
    /// their 2D embedding on a surface (kept to orient the next one).
    pub planar: Vec<[f64; 2]>,
}

/// The distance of two points.
#[inline]
fn distance<const D: usize>(p: [f64; D], q: [f64; D]) -> f64 {
    (0..D).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt()
}

fn check(name: &'static str, value: f64, ok: bool, why: &'static str) -> Result<(), TissueError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(TissueError::Parameter { name, value, why })
    }
}

impl<const D: usize> Tissue<D> {
    /// Triangulates `nodes` (in the plane, or their embedding for a surface
    /// in space), filters the boundary and lays out the DOFs of `spec`
    /// (nodes, then ξ of relaxed vertices).
    pub fn new(nodes: Vec<[f64; D]>, spec: TissueSpec) -> Result<Self, TissueError> {
        for (name, net) in [("nodal", &spec.nodal), ("vertex", &spec.vertex)] {
            for (b, br) in net.branches.iter().enumerate() {
                // validates every parameter of the material (rest 1 is a probe)
                br.material
                    .law(br.k, 1.0, spec.theta, spec.dt)
                    .map_err(|source| TissueError::Law {
                        network: name,
                        branch: b + 1,
                        source,
                    })?;
            }
        }
        check(
            "area_penalty",
            spec.area_penalty,
            spec.area_penalty >= 0.0,
            "a penalty ≥ 0",
        )?;
        check(
            "xi_penalty",
            spec.xi_penalty,
            spec.xi_penalty >= 0.0,
            "a penalty ≥ 0",
        )?;
        check(
            "wound.stiffness",
            spec.wound.stiffness,
            spec.wound.stiffness >= 0.0,
            "a stiffness factor ≥ 0",
        )?;
        check(
            "wound.ring_contractility",
            spec.wound.ring_contractility,
            true,
            "a finite factor",
        )?;
        if let Some(&a) = spec
            .wound
            .ablated
            .iter()
            .find(|&&a| a as usize >= nodes.len())
        {
            return Err(TissueError::Parameter {
                name: "wound.ablated",
                value: f64::from(a),
                why: "a node of the tissue",
            });
        }
        let planar = planar_points(&nodes, &spec, None)?;
        let topology = Topology::build(&planar, spec.tol_r)?;
        if topology.triangles().is_empty() {
            return Err(TissueError::Degenerate(format!(
                "the boundary filter (tol_r = {}) removed every triangle: the tissue is empty",
                spec.tol_r
            )));
        }
        let mut tissue = Self::with_topology(nodes, topology, spec, vec![])?;
        tissue.planar = planar;
        let u = tissue.initial_state();
        for (c, a) in tissue.topology.cells().iter().zip(tissue.cell_areas(&u)) {
            tissue.area0[c.node as usize] = a;
        }
        Ok(tissue)
    }

    /// A tissue on a given topology (e.g. a new triangulation of the current
    /// positions): the relaxed set is re-evaluated on it (triangles named
    /// in [`Relaxed::Triangles`] are those of the topology given) and the
    /// DOFs laid out anew; `area0` carries the cells' reference areas.
    pub fn with_topology(
        nodes: Vec<[f64; D]>,
        topology: Topology,
        spec: TissueSpec,
        mut area0: Vec<f64>,
    ) -> Result<Self, TissueError> {
        if topology.n_nodes() != nodes.len() {
            return Err(TissueError::TopologyMismatch {
                topology: topology.n_nodes(),
                nodes: nodes.len(),
            });
        }
        area0.resize(nodes.len(), f64::NAN);
        let n_tri = topology.triangles().len();
        let relaxed: Vec<bool> = match &spec.relaxed {
            Relaxed::None => vec![false; n_tri],
            Relaxed::All => vec![true; n_tri],
            Relaxed::TissueBoundary => {
                let mut r = vec![false; n_tri];
                topology
                    .boundary_triangles()
                    .iter()
                    .for_each(|&t| r[t as usize] = true);
                r
            }
            Relaxed::WoundEdge => {
                let ablated = ablated_flags(nodes.len(), &spec.wound.ablated);
                topology
                    .triangles()
                    .iter()
                    .map(|t| {
                        let cut = t.iter().filter(|&&n| ablated[n as usize]).count();
                        cut > 0 && cut < 3
                    })
                    .collect()
            }
            Relaxed::Triangles(list) => {
                let mut r = vec![false; n_tri];
                for &t in list {
                    *r.get_mut(t as usize)
                        .ok_or(TissueError::NoSuchTriangle(t))? = true;
                }
                r
            }
        };
        let mut dofs = DofMap::new(D, nodes.len());
        let xi_dof: Vec<Option<usize>> = relaxed
            .iter()
            .map(|&r| r.then(|| dofs.add_extra(2)))
            .collect();
        Ok(Tissue {
            nodes,
            topology,
            dofs,
            xi_dof,
            area0,
            spec,
            sets: TissueSets::default(),
            planar: Vec::new(),
        })
    }

    /// The initial state: node positions, then ξ at the barycentre.
    pub fn initial_state(&self) -> Vec<f64> {
        self.dofs.state(&self.nodes, 1.0 / 3.0)
    }

    /// Position of node `i` in state `u`.
    #[inline]
    pub fn node_position(&self, u: &[f64], i: usize) -> [f64; D] {
        self.dofs.position(u, i)
    }

    /// ξ of triangle `t`'s vertex in state `u`.
    pub fn xi(&self, u: &[f64], t: usize) -> [f64; 2] {
        match self.xi_dof[t] {
            Some(d) => [u[d], u[d + 1]],
            None => [1.0 / 3.0, 1.0 / 3.0],
        }
    }

    /// Position of triangle `t`'s vertex in state `u`.
    pub fn vertex_position(&self, u: &[f64], t: usize) -> [f64; D] {
        let [a, b, c] = self.topology.triangles()[t].map(|n| self.node_position(u, n as usize));
        let [x1, x2] = self.xi(u, t);
        let x3 = 1.0 - x1 - x2;
        std::array::from_fn(|k| x1 * a[k] + x2 * b[k] + x3 * c[k])
    }

    /// No DOF prescribed (start a constraint set from here).
    pub fn no_constraints(&self) -> Constraints {
        self.dofs.constraints()
    }

    /// Nodes whose initial `x` is within `tol` of the smallest `x`.
    pub fn left_side(&self, tol: f64) -> Vec<usize> {
        let min = self
            .nodes
            .iter()
            .map(|p| p[0])
            .fold(f64::INFINITY, f64::min);
        self.nodes_where(|p| p[0] <= min + tol)
    }

    /// Nodes whose initial `x` is within `tol` of the largest `x`.
    pub fn right_side(&self, tol: f64) -> Vec<usize> {
        let max = self
            .nodes
            .iter()
            .map(|p| p[0])
            .fold(f64::NEG_INFINITY, f64::max);
        self.nodes_where(|p| p[0] >= max - tol)
    }

    /// Nodes on the boundary of the filtered triangulation.
    pub fn boundary_nodes(&self) -> Vec<usize> {
        (0..self.nodes.len())
            .filter(|&i| self.topology.is_boundary_node(i))
            .collect()
    }

    /// Nodes that carry no stiffness of their own: without nodal bars, a
    /// node all of whose triangles have relaxed vertices only frames them —
    /// moving it can be undone by their ξ, held by nothing but the
    /// ξ-penalty. Such a node is a gauge of the parametrisation (its
    /// tangent is indefinite to first order in the vertex forces) and
    /// should be held; isolated nodes (no triangle) are listed too.
    pub fn gauge_nodes(&self) -> Vec<usize> {
        if !self.spec.nodal.is_empty() {
            return self
                .topology
                .isolated_nodes()
                .iter()
                .map(|&n| n as usize)
                .collect();
        }
        let mut framed = vec![true; self.nodes.len()];
        for (t, tri) in self.topology.triangles().iter().enumerate() {
            if self.xi_dof[t].is_none() {
                tri.iter().for_each(|&n| framed[n as usize] = false);
            }
        }
        (0..self.nodes.len()).filter(|&i| framed[i]).collect()
    }

    /// Nodes whose initial position satisfies `pred`.
    pub fn nodes_where(&self, pred: impl Fn([f64; D]) -> bool) -> Vec<usize> {
        (0..self.nodes.len())
            .filter(|&i| pred(self.nodes[i]))
            .collect()
    }

    /// The elements of the spec in the initial, stress-free configuration:
    /// one nodal bar per edge, one vertex bar per interior edge (in the
    /// topology's edge order), one area penalty per cell, one ξ-penalty per
    /// relaxed vertex — each only if its stiffness or penalty is positive.
    pub fn build_model(&mut self) -> Result<Model, TissueError> {
        self.build_model_at(&self.initial_state())
    }

    /// The elements of the spec, stress-free in the state `u` (rest lengths
    /// the current lengths, histories fresh); cells take their reference
    /// area from [`Tissue::area0`], or their area in `u` if they have none.
    /// The handles of the model's sets go to [`Tissue::sets`].
    pub fn build_model_at(&mut self, u: &[f64]) -> Result<Model, TissueError> {
        let (model, sets) = self.model_at(u)?;
        self.sets = sets;
        Ok(model)
    }

    fn model_at(&self, u: &[f64]) -> Result<(Model, TissueSets<D>), TissueError> {
        let spec = &self.spec;
        let tris = self.topology.triangles();
        let dofs = &self.dofs;
        let mut model = Model::new(self.dofs);
        let mut handles = TissueSets::default();
        let law = |network: &'static str, b: usize, br: &Branch, rest: f64| {
            br.material
                .law(br.k, rest, spec.theta, spec.dt)
                .map_err(|source| TissueError::Law {
                    network,
                    branch: b + 1,
                    source,
                })
        };
        if !spec.nodal.is_empty() {
            let mut sets: Vec<_> = (0..spec.nodal.branches.len())
                .map(|b| ElementSet::on(sets::branch(sets::NODAL, b), dofs))
                .collect();
            for e in self.topology.edges() {
                let [a, b] = e.nodes.map(|n| n as usize);
                let l = distance(self.node_position(u, a), self.node_position(u, b));
                if l <= 0.0 {
                    return Err(TissueError::Degenerate(format!(
                        "nodes {a} and {b} coincide"
                    )));
                }
                let part = self.nodal_part(e.nodes);
                for (k, (set, br)) in sets.iter_mut().zip(&spec.nodal.branches).enumerate() {
                    let br = &self.wounded(*br, part);
                    set.push_nodes(NodalBarN::of(law("nodal", k, br, l)?), dofs, &[a, b], &[])?;
                }
            }
            for set in sets {
                handles.nodal.push(model.add(set)?);
            }
        }
        if !spec.vertex.is_empty() {
            let mut sets: Vec<_> = (0..spec.vertex.branches.len())
                .map(|b| ElementSet::on(sets::branch(sets::VERTEX, b), dofs))
                .collect();
            for e in self.topology.interior_edges() {
                let [ti, tj] = e.triangles.map(|t| t as usize);
                let mut nodes: Vec<usize> = tris[ti].iter().map(|&n| n as usize).collect();
                let extra = tris[tj]
                    .iter()
                    .map(|&n| n as usize)
                    .find(|n| !nodes.contains(n));
                nodes.extend(extra);
                let mut xis = Vec::new();
                let vi = self.local_vertex(ti, &nodes, &mut xis);
                let vj = self.local_vertex(tj, &nodes, &mut xis);
                let (yi, yj) = (self.vertex_position(u, ti), self.vertex_position(u, tj));
                let l = distance(yi, yj);
                if l <= 0.0 {
                    return Err(TissueError::Degenerate(format!(
                        "vertices of triangles {ti} and {tj} coincide"
                    )));
                }
                let rest = l / (1.0 + spec.vertex_prestrain);
                let part = self.vertex_part(e.nodes);
                for (k, (set, br)) in sets.iter_mut().zip(&spec.vertex.branches).enumerate() {
                    let br = &self.wounded(*br, part);
                    set.push_nodes(
                        VertexBarN::of(vi, vj, law("vertex", k, br, rest)?),
                        dofs,
                        &nodes,
                        &xis,
                    )?;
                }
            }
            for set in sets {
                handles.vertex.push(model.add(set)?);
            }
        }
        if spec.area_penalty > 0.0 {
            let mut set = ElementSet::on(sets::AREA, dofs);
            for cell in self
                .topology
                .cells()
                .iter()
                .filter(|c| self.has_area_term(c.node))
            {
                let (ring, nodes, xis) = self.cell_ring(cell.node as usize);
                // a cell element holds at most MAX_DOFS local DOFs (a ring of
                // 12 neighbours with every vertex relaxed needs 50)
                let ndofs = dofs.dim() * nodes.len() + xis.len();
                if ndofs > MAX_DOFS || ring.len() > MAX_DOFS / 2 {
                    return Err(TissueError::Degenerate(format!(
                        "cell {} has {} ring vertices and {ndofs} local DOFs, more than an area element holds ({MAX_DOFS})",
                        cell.node,
                        ring.len(),
                    )));
                }
                let mut area = CellAreaN::of(ring, spec.area_penalty, 0.0);
                let local = self.local_state(u, &nodes, &xis);
                let reference = self
                    .area0
                    .get(cell.node as usize)
                    .copied()
                    .unwrap_or(f64::NAN);
                area.area0 = if reference.is_finite() {
                    reference
                } else {
                    area.area(&local)
                };
                if area.area0 <= 0.0 {
                    return Err(TissueError::Degenerate(format!(
                        "cell {} has area {}",
                        cell.node, area.area0
                    )));
                }
                set.push_nodes(area, dofs, &nodes, &xis)?;
            }
            handles.area = Some(model.add(set)?);
        }
        if (spec.xi_penalty > 0.0 || spec.xi_bound) && self.xi_dof.iter().any(Option::is_some) {
            let mut xi = ElementSet::on(sets::XI, dofs);
            let stiffness = spec
                .nodal
                .branches
                .iter()
                .chain(&spec.vertex.branches)
                .map(|b| b.k)
                .chain([spec.area_penalty, spec.xi_penalty])
                .fold(0.0, f64::max);
            let kappa = if spec.xi_bound {
                XI_BOUND_FACTOR * stiffness
            } else {
                0.0
            };
            for &d in self.xi_dof.iter().flatten() {
                xi.push_nodes(
                    XiPenalty::new(spec.xi_penalty, [1.0 / 3.0, 1.0 / 3.0])
                        .with_bound(kappa, XI_MARGIN),
                    dofs,
                    &[],
                    &[d, d + 1],
                )?;
            }
            handles.xi = Some(model.add(xi)?);
        }
        Ok((model, handles))
    }

    /// The ring of cell `m` (its node) as an element sees it: the
    /// counter-clockwise ring of vertices over local node slots, the
    /// global nodes of those slots (the cell's node first, then its
    /// neighbours) and the global ξ DOFs of relaxed ring vertices, in the
    /// local order the vertices name them — what an element over a cell
    /// (an area, a perimeter) is pushed with
    /// ([`ElementSet::push_nodes`]`(element, &tissue.dofs, &nodes, &xis)`).
    ///
    /// # Panics
    /// If `m` is not a cell of the topology.
    pub fn cell_ring(&self, m: usize) -> (Vec<Vertex>, Vec<usize>, Vec<usize>) {
        let cells = self.topology.cells();
        let cell = cells
            .binary_search_by_key(&(m as u32), |c| c.node)
            .map(|k| &cells[k])
            .unwrap_or_else(|_| panic!("node {m} is not a cell"));
        let tris = self.topology.triangles();
        let mut nodes = vec![m];
        for &t in &cell.ring {
            for &n in &tris[t as usize] {
                if !nodes.contains(&(n as usize)) {
                    nodes.push(n as usize);
                }
            }
        }
        let mut xis = Vec::new();
        let ring = cell
            .ring
            .iter()
            .map(|&t| self.local_vertex(t as usize, &nodes, &mut xis))
            .collect();
        (ring, nodes, xis)
    }

    /// The local DOF values of an element over `nodes` and the extra DOFs
    /// `xis`, gathered from the global state `u`.
    pub fn local_state(&self, u: &[f64], nodes: &[usize], xis: &[usize]) -> Vec<f64> {
        let mut dofs = Vec::with_capacity(self.dofs.dim() * nodes.len() + xis.len());
        self.dofs.expand(nodes, xis, &mut dofs);
        dofs.iter().map(|&d| u[d]).collect()
    }

    /// Whether node `n` is an ablated cell.
    pub fn is_ablated(&self, n: u32) -> bool {
        self.spec.wound.ablated.contains(&n)
    }

    /// Whether cell `n` carries an area term (ablated cells do not).
    pub fn has_area_term(&self, n: u32) -> bool {
        self.spec.area_penalty > 0.0 && !self.is_ablated(n)
    }

    /// Where the nodal bar on edge `nodes` sits: interior if an end is
    /// ablated.
    pub fn nodal_part(&self, nodes: [u32; 2]) -> WoundPart {
        if nodes.iter().any(|&n| self.is_ablated(n)) {
            WoundPart::Interior
        } else {
            WoundPart::Intact
        }
    }

    /// Where the vertex bar across edge `nodes` sits: interior between two
    /// ablated cells, ring between an ablated and an intact one.
    pub fn vertex_part(&self, nodes: [u32; 2]) -> WoundPart {
        match nodes.iter().filter(|&&n| self.is_ablated(n)).count() {
            0 => WoundPart::Intact,
            1 => WoundPart::Ring,
            _ => WoundPart::Interior,
        }
    }

    /// A branch as the wound makes it for a bar in `part`.
    fn wounded(&self, br: Branch, part: WoundPart) -> Branch {
        match part {
            WoundPart::Intact => br,
            WoundPart::Interior => br.stiffer(self.spec.wound.stiffness),
            WoundPart::Ring => br.more_contractile(self.spec.wound.ring_contractility),
        }
    }

    /// The vertex of triangle `t` in an element whose local nodes are
    /// `nodes`, followed by the extra DOFs `xis`; a relaxed vertex appends
    /// its ξ DOFs to `xis` (once).
    pub fn local_vertex(&self, t: usize, nodes: &[usize], xis: &mut Vec<usize>) -> Vertex {
        let slot = |n: u32| nodes.iter().position(|&k| k == n as usize).unwrap_or(0) as u8;
        let first = self.dofs.dim() * nodes.len();
        let xi = match self.xi_dof[t] {
            None => Xi::BARYCENTRE,
            Some(d) => {
                let local = xis.iter().position(|&k| k == d).unwrap_or_else(|| {
                    xis.extend([d, d + 1]);
                    xis.len() - 2
                });
                Xi::Dof((first + local) as u8)
            }
        };
        Vertex {
            nodes: self.topology.triangles()[t].map(slot),
            xi,
        }
    }
}

fn ablated_flags(n: usize, ablated: &[u32]) -> Vec<bool> {
    let mut f = vec![false; n];
    ablated
        .iter()
        .filter(|&&a| (a as usize) < n)
        .for_each(|&a| f[a as usize] = true);
    f
}
