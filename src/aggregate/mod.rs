//! A 3D cell aggregate (MODEL.md §13, the source's S2): the cell-centred
//! model in space. Cell centres are the nodes; their filtered 3D Delaunay
//! tetrahedralisation ([`Tetrahedra`]) gives the nodal bars, which act in
//! ℝ³ with any law of the nodal network; loads and constraints are per
//! component. Remodelling re-tetrahedralises the current positions and
//! carries the state over (surviving bars keep law and history, new ones
//! follow a [`RestPolicy`], the L-tensor being the 3×3 one). Cells are
//! drawn as Voronoi regions ([`voronoi`]) — output only, never simulated.

pub mod voronoi;

use crate::dofs::DofMap;
use crate::model::{ConnectivityError, ElementSet, Model, SetHandle};
use crate::remodel::RestPolicy;
use crate::remodel::ltensor::LTensors;
use crate::tissue::{Network, TissueLaw, sets};
use crate::topology::tetra::{DEFAULT_TOL_Q, Delaunay3Error, EdgeDiff, SliverMeasure, Tetrahedra};
use monolayer_elements::NodalBarN;
use monolayer_elements::law::{BarLaw, LawError};
use monolayer_elements::nalgebra::Vector3;

/// What an aggregate simulates.
#[derive(Clone, Debug, PartialEq)]
pub struct AggregateSpec {
    /// The nodal-bar network (branches in parallel on every bar).
    pub nodal: Network,
    /// The hull filter's tolerance on `q = 3r/R` of tetrahedra.
    pub tol_q: f64,
    /// Where a remesh measures the quality of a new tetrahedron for the
    /// sliver rule (tetrahedra kept before are material and stay:
    /// [`Tetrahedra::rebuild`]).
    pub sliver: SliverQuality,
    /// Time step `Δt` of the laws that evolve in time.
    pub dt: f64,
    /// θ of the θ-scheme.
    pub theta: f64,
}

impl Default for AggregateSpec {
    fn default() -> Self {
        Self {
            nodal: Network::elastic(1.0),
            tol_q: DEFAULT_TOL_Q,
            sliver: SliverQuality::default(),
            dt: 1.0,
            theta: 0.5,
        }
    }
}

/// Where a remesh measures the quality `q = 3r/R` of a tetrahedron that
/// was not kept before, for the hull filter's sliver rule
/// ([`SliverMeasure`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SliverQuality {
    /// On the current positions.
    #[default]
    Current,
    /// On the nodes' initial positions [`Aggregate::nodes`].
    Reference,
}

/// Why an aggregate could not be built.
#[derive(Debug, thiserror::Error)]
pub enum AggregateError {
    /// The tetrahedralisation failed (too few points, a bad coordinate…).
    #[error(transparent)]
    Delaunay(#[from] Delaunay3Error),
    /// A node is in no kept tetrahedron (the filter took all of its
    /// neighbours): it would have no bar.
    #[error(
        "node {0} is in no tetrahedron of the filtered tetrahedralisation (no bar would hold it)"
    )]
    Isolated(usize),
    /// The network has no branch.
    #[error("an aggregate needs a nodal network with at least one branch")]
    NoBars,
    /// A bar law's parameters are invalid.
    #[error("nodal network, branch {branch}: {source}")]
    Law {
        /// 1-based branch.
        branch: usize,
        /// The law's complaint.
        source: LawError,
    },
    /// Internal connectivity error (a bug).
    #[error(transparent)]
    Connectivity(#[from] ConnectivityError),
    /// Two nodes of a bar coincide.
    #[error("degenerate geometry: nodes {0} and {1} coincide")]
    Degenerate(usize, usize),
}

/// A 3D aggregate: nodes, their tetrahedra and bars, the DOF layout.
pub struct Aggregate {
    /// Initial node positions (node index = cell id).
    pub nodes: Vec<[f64; 3]>,
    /// The filtered Delaunay tetrahedralisation; its edges are the bars.
    pub tetrahedra: Tetrahedra,
    /// Three DOFs per node.
    pub dofs: DofMap,
    /// What was asked for.
    pub spec: AggregateSpec,
    /// The nodal-bar sets (one per branch) of the model last built.
    pub bars: Vec<SetHandle<NodalBarN<TissueLaw, 3>>>,
}

fn direction(p: [f64; 3], q: [f64; 3]) -> Vector3<f64> {
    Vector3::from(q) - Vector3::from(p)
}

impl Aggregate {
    /// Tetrahedralises `nodes` and filters the hull.
    pub fn new(nodes: Vec<[f64; 3]>, spec: AggregateSpec) -> Result<Self, AggregateError> {
        if spec.nodal.is_empty() {
            return Err(AggregateError::NoBars);
        }
        for (b, br) in spec.nodal.branches.iter().enumerate() {
            br.material
                .law(br.k, 1.0, spec.theta, spec.dt)
                .map_err(|source| AggregateError::Law {
                    branch: b + 1,
                    source,
                })?;
        }
        let tetrahedra = Tetrahedra::build(&nodes, spec.tol_q)?;
        Self::with_tetrahedra(nodes, tetrahedra, spec)
    }

    fn with_tetrahedra(
        nodes: Vec<[f64; 3]>,
        tetrahedra: Tetrahedra,
        spec: AggregateSpec,
    ) -> Result<Self, AggregateError> {
        if let Some(&i) = tetrahedra.isolated_nodes().first() {
            return Err(AggregateError::Isolated(i as usize));
        }
        let dofs = DofMap::new(3, nodes.len());
        Ok(Self {
            nodes,
            tetrahedra,
            dofs,
            spec,
            bars: Vec::new(),
        })
    }

    /// The initial state: the node positions.
    pub fn initial_state(&self) -> Vec<f64> {
        self.dofs.state(&self.nodes, 0.0)
    }

    /// Node `i`'s position in state `u`.
    pub fn node_position(&self, u: &[f64], i: usize) -> [f64; 3] {
        let d = self.dofs.node(i, 0);
        [u[d], u[d + 1], u[d + 2]]
    }

    /// The current positions of all nodes.
    pub fn positions(&self, u: &[f64]) -> Vec<[f64; 3]> {
        (0..self.nodes.len())
            .map(|i| self.node_position(u, i))
            .collect()
    }

    /// The nodes whose coordinate `c` is within `tol` of its smallest
    /// (`low`) or largest value among the initial positions.
    pub fn face(&self, c: usize, low: bool, tol: f64) -> Vec<usize> {
        let values = self.nodes.iter().map(|p| p[c]);
        let end = if low {
            values.fold(f64::INFINITY, f64::min)
        } else {
            values.fold(f64::NEG_INFINITY, f64::max)
        };
        (0..self.nodes.len())
            .filter(|&i| (self.nodes[i][c] - end).abs() <= tol)
            .collect()
    }

    /// The bars, stress-free in state `u` (one set per branch, in the
    /// order of the tetrahedralisation's edges); the handles go to
    /// [`Aggregate::bars`].
    pub fn build_model_at(&mut self, u: &[f64]) -> Result<Model, AggregateError> {
        let spec = &self.spec;
        let mut model = Model::new(self.dofs);
        let mut sets: Vec<_> = (0..spec.nodal.branches.len())
            .map(|b| ElementSet::on(sets::branch(sets::NODAL, b), &self.dofs))
            .collect();
        for &[a, b] in self.tetrahedra.edges() {
            let (a, b) = (a as usize, b as usize);
            let l = direction(self.node_position(u, a), self.node_position(u, b)).norm();
            if l.is_nan() || l <= 0.0 {
                return Err(AggregateError::Degenerate(a, b));
            }
            for (k, (set, br)) in sets.iter_mut().zip(&spec.nodal.branches).enumerate() {
                let law = br
                    .material
                    .law(br.k, l, spec.theta, spec.dt)
                    .map_err(|source| AggregateError::Law {
                        branch: k + 1,
                        source,
                    })?;
                set.push_nodes(NodalBarN::of(law), &self.dofs, &[a, b], &[])?;
            }
        }
        self.bars.clear();
        for set in sets {
            self.bars.push(model.add(set)?);
        }
        Ok(model)
    }

    /// The tension `dW/dl` of every bar (first branch) in state `u`, in
    /// edge order.
    pub fn tensions(&self, model: &Model, u: &[f64]) -> Vec<f64> {
        let Some(&h) = self.bars.first() else {
            return Vec::new();
        };
        model[h]
            .elements()
            .iter()
            .zip(self.tetrahedra.edges())
            .map(|(bar, &[a, b])| {
                let l = direction(
                    self.node_position(u, a as usize),
                    self.node_position(u, b as usize),
                )
                .norm();
                bar.law.tension(l)
            })
            .collect()
    }

    /// Re-tetrahedralises the positions of state `u` (model `model`,
    /// history committed; [`Tetrahedra::rebuild`]: the tetrahedra kept
    /// before stay, new ones face the sliver rule measured as
    /// [`AggregateSpec::sliver`] says) and carries the state over: surviving bars keep
    /// their law and history, new ones get rest lengths by `policy`
    /// (`Keep`: the distance of the ends in the initial configuration;
    /// `LTensor`: from the 3×3 L-tensors of their ends, the current length
    /// where a node's bars do not span space). `None` when the
    /// tetrahedralisation did not change (decided exactly, without
    /// rebuilding, when it pays: [`Tetrahedra::rebuild_is_unchanged`]).
    pub fn remesh(
        &self,
        model: &Model,
        u: &[f64],
        policy: RestPolicy,
    ) -> Result<Option<(Aggregate, Model, EdgeDiff)>, AggregateError> {
        let positions = self.positions(u);
        let measure = match self.spec.sliver {
            SliverQuality::Current => SliverMeasure::Current,
            SliverQuality::Reference => SliverMeasure::Reference(&self.nodes),
        };
        if self.tetrahedra.rebuild_is_unchanged(&positions, measure) {
            return Ok(None);
        }
        let tetrahedra = self.tetrahedra.rebuild(&positions, measure)?;
        let diff = self.tetrahedra.diff(&tetrahedra);
        if diff.is_empty() {
            return Ok(None);
        }
        let mut new = Self::with_tetrahedra(self.nodes.clone(), tetrahedra, self.spec.clone())?;
        let mut new_model = new.build_model_at(u)?;
        let tensors = (policy == RestPolicy::LTensor).then(|| {
            let first = self.bars.first().map(|&h| model[h].elements());
            let bars = self
                .tetrahedra
                .edges()
                .iter()
                .enumerate()
                .filter_map(|(k, &[a, b])| {
                    let rest = first?.get(k)?.law.committed_rest()?;
                    let (a, b) = (a as usize, b as usize);
                    Some(([a, b], direction(positions[a], positions[b]), rest))
                });
            LTensors::<3>::fit_bars(self.nodes.len(), bars.collect::<Vec<_>>())
        });
        for (&old_set, &set) in self.bars.iter().zip(&new.bars) {
            let old_bars = model[old_set].elements();
            let edges = new.tetrahedra.edges().to_vec();
            for (bar, &[a, b]) in new_model[set].elements_mut().iter_mut().zip(&edges) {
                if let Some(old) = self
                    .tetrahedra
                    .find_edge(a, b)
                    .and_then(|k| old_bars.get(k))
                {
                    bar.law = old.law.clone();
                    continue;
                }
                let (a, b) = (a as usize, b as usize);
                let d = direction(positions[a], positions[b]);
                let l = d.norm();
                let rest = match policy {
                    RestPolicy::Refresh => l,
                    RestPolicy::Keep => direction(self.nodes[a], self.nodes[b]).norm(),
                    RestPolicy::LTensor => tensors.as_ref().map_or(l, |t| t.rest_length(a, b, d)),
                };
                bar.law.reset_rest(rest, l);
            }
        }
        Ok(Some((new, new_model, diff)))
    }
}

/// A perturbed cubic lattice of `nx × ny × nz` points of unit spacing,
/// each moved by a uniform random offset in `[−amplitude, amplitude]³`
/// (seeded). The source's S2 is a `5 × 5 × 9` lattice (225 nodes; here
/// `9 × 5 × 5`, long along `x`).
pub fn perturbed_lattice(
    nx: usize,
    ny: usize,
    nz: usize,
    amplitude: f64,
    seed: u64,
) -> Vec<[f64; 3]> {
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    let mut rng = StdRng::seed_from_u64(seed);
    let mut p = Vec::with_capacity((nx * ny * nz).min(1 << 22));
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let mut q = [i as f64, j as f64, k as f64];
                if amplitude > 0.0 {
                    q.iter_mut()
                        .for_each(|c| *c += rng.random_range(-amplitude..amplitude));
                }
                p.push(q);
            }
        }
    }
    p
}

/// Per bar (edge order): current length, committed rest length, strain and
/// tension of the first branch (0 where a law has no rest length or a
/// tension is not finite).
struct BarFields {
    length: Vec<f64>,
    rest: Vec<f64>,
    strain: Vec<f64>,
    tension: Vec<f64>,
}

impl Aggregate {
    /// The bars' fields at the node positions `nodes`.
    fn bar_fields(&self, model: &Model, nodes: &[[f64; 3]]) -> BarFields {
        let laws = self.bars.first().map(|&h| model[h].elements());
        let mut f = BarFields {
            length: Vec::new(),
            rest: Vec::new(),
            strain: Vec::new(),
            tension: Vec::new(),
        };
        for (k, &[a, b]) in self.tetrahedra.edges().iter().enumerate() {
            let l = direction(nodes[a as usize], nodes[b as usize]).norm();
            let law = laws.and_then(|b| b.get(k)).map(|b| &b.law);
            let r = law.and_then(|w| w.committed_rest()).unwrap_or(0.0);
            let t: f64 = law.map_or(0.0, |w| w.tension(l));
            f.length.push(l);
            f.rest.push(r);
            f.strain.push(if r > 0.0 { l / r - 1.0 } else { 0.0 });
            f.tension.push(if t.is_finite() { t } else { 0.0 });
        }
        f
    }
}

/// The offset of the nodes closing the hull cells' Voronoi regions, in
/// units of the mean bar length.
pub const VORONOI_OFFSET: f64 = 0.5;

impl Aggregate {
    /// The aggregate in state `u` as a frame: the nodes, the bars (`rest`,
    /// `strain`, `tension` of the first branch), the tetrahedra, and the
    /// cells as Voronoi regions (each face a polygon, `cell_id` its node) —
    /// when they can be computed; a frame without cells otherwise.
    pub fn frame(&self, model: &Model, u: &[f64], time: f64) -> crate::output::Frame {
        use crate::output::{Field, Frame};
        let nodes = self.positions(u);
        let edges = self.tetrahedra.edges();
        let bars = self.bar_fields(model, &nodes);
        let mean = bars.length.iter().sum::<f64>() / bars.length.len().max(1) as f64;
        let cells = voronoi::voronoi_cells(
            &nodes,
            self.tetrahedra.boundary_triangles(),
            VORONOI_OFFSET * mean,
        )
        .unwrap_or_default();
        let boundary = (0..nodes.len()).map(|i| self.tetrahedra.is_boundary_node(i));
        let ids = cells.cell.iter().map(|&c| c as i32);
        let displacement: Vec<[f64; 3]> = nodes
            .iter()
            .zip(&self.nodes)
            .map(|(p, x)| std::array::from_fn(|k| p[k] - x[k]))
            .collect();
        Frame {
            time,
            nodes,
            nodal_bars: edges.to_vec(),
            tetrahedra: self.tetrahedra.tetrahedra().to_vec(),
            nodal_bar_fields: vec![
                Field::new("rest_length", bars.rest),
                Field::new("strain", bars.strain),
                Field::new("tension", bars.tension),
            ],
            vertices: cells.vertices,
            cells: cells.faces,
            cell_fields: vec![Field::integer("cell_id", ids)],
            node_fields: vec![
                Field::integer("node", 0..displacement.len() as i32),
                Field::flag("boundary", boundary),
                Field::vectors("displacement", &displacement),
            ],
            ..Frame::default()
        }
    }
}

impl Aggregate {
    /// A picture frame of the aggregate seen from `+z`: its hull triangles
    /// that face up (outward normal with `z > 0`) as cells over the nodes,
    /// each with the mean `strain` of its three bars, and the bars — for
    /// [`crate::output::plot_frame`], which draws the `x`–`y` projection.
    pub fn top_view(&self, model: &Model, u: &[f64], time: f64) -> crate::output::Frame {
        use crate::output::{Field, Frame};
        let nodes = self.positions(u);
        let strain = self.bar_fields(model, &nodes).strain;
        let (mut cells, mut values) = (Vec::new(), Vec::new());
        for t in self.tetrahedra.boundary_triangles() {
            let [a, b, c] = t.map(|i| Vector3::from(nodes[i as usize]));
            if (b - a).cross(&(c - a)).z <= 0.0 {
                continue;
            }
            let edges = [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]];
            let mean = edges
                .iter()
                .filter_map(|&[p, q]| self.tetrahedra.find_edge(p, q))
                .filter_map(|k| strain.get(k))
                .sum::<f64>()
                / 3.0;
            cells.push(t.to_vec());
            values.push(mean);
        }
        Frame {
            time,
            vertices: nodes.clone(),
            nodes,
            nodal_bars: self.tetrahedra.edges().to_vec(),
            cells,
            cell_fields: vec![Field::new("strain", values)],
            ..Frame::default()
        }
    }
}
