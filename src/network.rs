//! Plain bar networks (trusses) in the plane or in space: nodes, bars of
//! any built-in law, supports and loads — the framework used without any
//! tissue.

use crate::dofs::DofMap;
use crate::model::{ElementSet, Model, SetHandle};
use crate::system::{SetupError, System};
use monolayer_elements::law::{AnyLaw, BarLaw, LawError, Material};
use monolayer_elements::nalgebra::SVector;
use monolayer_elements::{NodalBarN, NodalLoadN};

/// A bar between nodes `i` and `j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bar {
    /// First node.
    pub i: usize,
    /// Second node.
    pub j: usize,
    /// Stiffness `k` of the strain law `½ k (l/L − 1)²` (see
    /// [`monolayer_elements::law`]; a spring `½ k_s (l − L)²` is
    /// `k = k_s L²`).
    pub k: f64,
    /// Rest length; `None` takes the initial length (a stress-free start).
    pub rest: Option<f64>,
    /// The law: elastic, or a rheological law whose rest length (or
    /// stress) evolves over time steps of [`BarNetworkN::time_step`].
    pub material: Material,
}

/// A support: component `component` of node `node` held at `value`
/// (`None`: at its initial coordinate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Support {
    /// The node.
    pub node: usize,
    /// The component (0: x, 1: y, 2: z).
    pub component: usize,
    /// The prescribed coordinate; `None` holds the initial one.
    pub value: Option<f64>,
}

/// A bar network in `ℝ^D`: elastic bars between nodes, supports, nodal
/// loads. [`BarNetwork`] in the plane, [`BarNetwork3`] in space.
#[derive(Clone, Debug, PartialEq)]
pub struct BarNetworkN<const D: usize> {
    /// Node positions.
    pub nodes: Vec<SVector<f64, D>>,
    /// Bars.
    pub bars: Vec<Bar>,
    /// Supports.
    pub supports: Vec<Support>,
    /// Nodal forces.
    pub loads: Vec<(usize, SVector<f64, D>)>,
    /// The time step `Δt` of the rheological laws (an elastic network
    /// ignores it; default 1).
    pub time_step: f64,
    /// `θ` of their θ-scheme, in (0, 1] (default 1: backward Euler).
    pub theta: f64,
}

/// A plane truss.
pub type BarNetwork = BarNetworkN<2>;
/// A space truss.
pub type BarNetwork3 = BarNetworkN<3>;

impl<const D: usize> Default for BarNetworkN<D> {
    fn default() -> Self {
        Self {
            nodes: Vec::new(),
            bars: Vec::new(),
            supports: Vec::new(),
            loads: Vec::new(),
            time_step: 1.0,
            theta: 1.0,
        }
    }
}

/// A network's system and the handles of its two sets.
pub struct NetworkSystem<const D: usize> {
    /// The system to solve.
    pub system: System,
    /// The bars, in the order of [`BarNetworkN::bars`].
    pub bars: SetHandle<NodalBarN<AnyLaw, D>>,
    /// The loads, in the order of [`BarNetworkN::loads`].
    pub loads: SetHandle<NodalLoadN<D>>,
}

impl<const D: usize> NetworkSystem<D> {
    /// The tension `t = dW/dl` of every bar at the state `u`, in the order
    /// of [`BarNetworkN::bars`] (positive in tension).
    pub fn tensions(&self, u: &[f64]) -> Vec<f64> {
        self.per_bar(u, |law, l| law.tension(l))
    }

    /// The strain `l/L − 1` of every bar at the state `u`, with `L` the
    /// rest length its law gives at `l` for the step under way.
    pub fn strains(&self, u: &[f64]) -> Vec<f64> {
        self.per_bar(u, |law, l| l / law.rest_length(l) - 1.0)
    }

    /// `f(law, l)` of every bar at its length `l` in the state `u`.
    fn per_bar(&self, u: &[f64], f: impl Fn(&AnyLaw, f64) -> f64) -> Vec<f64> {
        let set = &self.system.model()[self.bars];
        let mut local = [0.0; monolayer_elements::MAX_DOFS];
        set.elements()
            .iter()
            .enumerate()
            .map(|(k, bar)| {
                let (l, _) = NodalBarN::<AnyLaw, D>::length(set.gather(k, u, &mut local));
                f(&bar.law, l)
            })
            .collect()
    }
}

impl<const D: usize> BarNetworkN<D> {
    /// Adds a node at `x` (`[x, y]`, `[x, y, z]` or a nalgebra vector),
    /// returning its index.
    pub fn add_node(&mut self, x: impl Into<SVector<f64, D>>) -> usize {
        self.nodes.push(x.into());
        self.nodes.len() - 1
    }

    /// Adds a stress-free elastic bar of stiffness `k` between `i` and `j`.
    pub fn bar(&mut self, i: usize, j: usize, k: f64) -> &mut Self {
        self.bars.push(Bar {
            i,
            j,
            k,
            rest: None,
            material: Material::Elastic,
        });
        self
    }

    /// Holds node `i` at its initial position (every component).
    pub fn pin(&mut self, i: usize) -> &mut Self {
        for component in 0..D {
            self.supports.push(Support {
                node: i,
                component,
                value: None,
            });
        }
        self
    }

    /// Holds component `c` of node `i` at its initial coordinate.
    pub fn hold(&mut self, i: usize, c: usize) -> &mut Self {
        self.supports.push(Support {
            node: i,
            component: c,
            value: None,
        });
        self
    }

    /// Applies the force `f` at node `i`.
    pub fn load(&mut self, i: usize, f: impl Into<SVector<f64, D>>) -> &mut Self {
        self.loads.push((i, f.into()));
        self
    }

    /// The DOF layout: `D` DOFs per node.
    pub fn dofs(&self) -> DofMap {
        DofMap::new(D, self.nodes.len())
    }

    /// The initial state vector `[x0, y0, (z0,) x1, …]`.
    pub fn state(&self) -> Vec<f64> {
        self.nodes.iter().flat_map(|p| p.iter().copied()).collect()
    }

    /// The position of node `i` in the state `u`.
    pub fn position(&self, u: &[f64], i: usize) -> SVector<f64, D> {
        SVector::from_fn(|c, _| u[D * i + c])
    }

    /// The system to solve: one set of nodal bars, one of loads; supports
    /// held at their initial coordinates or prescribed to their values.
    pub fn system(&self) -> Result<System, SetupError> {
        self.build().map(|s| s.system)
    }

    /// [`BarNetworkN::system`] with the handles of the bar and load sets
    /// (for tensions: the law of bar `b` is `system.set(bars)[b].law`).
    pub fn build(&self) -> Result<NetworkSystem<D>, SetupError> {
        let nodes = self.nodes.len();
        let named = self
            .bars
            .iter()
            .flat_map(|b| [("a bar", b.i), ("a bar", b.j)])
            .chain(self.loads.iter().map(|&(i, _)| ("a load", i)))
            .chain(self.supports.iter().map(|s| ("a support", s.node)));
        for (what, node) in named {
            if node >= nodes {
                return Err(SetupError::NoSuchNode { what, node, nodes });
            }
        }
        if let Some(s) = self.supports.iter().find(|s| s.component >= D) {
            return Err(SetupError::NoSuchComponent {
                node: s.node,
                component: s.component,
                dim: D,
            });
        }
        let dofs = self.dofs();
        let mut bars = ElementSet::on("bars", &dofs);
        for (index, b) in self.bars.iter().enumerate() {
            let length = (self.nodes[b.i] - self.nodes[b.j]).norm();
            let rest = b.rest.unwrap_or(length);
            // a rest-length law's history starts at the initial length; a
            // Maxwell bar's committed state is unstrained at its rest length
            let law = |b: &Bar| {
                Ok::<_, LawError>(
                    match b.material.law(b.k, rest, self.theta, self.time_step)? {
                        AnyLaw::Active(law) => AnyLaw::Active(law.with_history(rest, length)?),
                        AnyLaw::PowerLaw(law) => AnyLaw::PowerLaw(law.with_history(rest, length)?),
                        AnyLaw::Dashpot(law) => AnyLaw::Dashpot(law.with_length(length)?),
                        law => law,
                    },
                )
            };
            let law = law(b).map_err(|source| SetupError::Law { bar: index, source })?;
            bars.push_nodes(NodalBarN::of(law), &dofs, &[b.i, b.j], &[])?;
        }
        let mut loads = ElementSet::on("loads", &dofs);
        for &(i, f) in &self.loads {
            loads.push_nodes(NodalLoadN::of(f), &dofs, &[i], &[])?;
        }
        let mut model = Model::new(dofs);
        let bars = model.add(bars)?;
        let loads = model.add(loads)?;
        let mut constraints = dofs.constraints();
        for s in &self.supports {
            let d = dofs.node(s.node, s.component);
            match s.value {
                Some(v) => constraints.prescribe(d, v),
                None => constraints.fix(d),
            }
        }
        Ok(NetworkSystem {
            system: System::new(model, constraints)?,
            bars,
            loads,
        })
    }

    /// [`BarNetworkN::build`] after a change to the network (bars added,
    /// supports, loads, the time step): the bars `previous` already had —
    /// the first ones of [`BarNetworkN::bars`], in order — keep their laws'
    /// committed history (a creeping or contracting bar goes on from where
    /// its last committed step left it; the time step and scheme are this
    /// network's), bars added since start theirs as [`BarNetworkN::build`]
    /// does. Fewer bars than `previous` had, or a bar whose law is not the
    /// one it had, is [`SetupError::NotAContinuation`].
    pub fn rebuild(&self, previous: &NetworkSystem<D>) -> Result<NetworkSystem<D>, SetupError> {
        let old = previous.system.model()[previous.bars].elements();
        if self.bars.len() < old.len() {
            return Err(SetupError::NotAContinuation {
                bar: self.bars.len(),
                why: "was removed",
            });
        }
        let mut next = self.build()?;
        let new = next
            .system
            .elements_mut(next.bars)
            .expect("the bar set belongs to the system just built");
        for (bar, (new, old)) in new.iter_mut().zip(old).enumerate() {
            if !new.law.continue_from(&old.law) {
                return Err(SetupError::NotAContinuation {
                    bar,
                    why: "has another law",
                });
            }
        }
        Ok(next)
    }
}

impl BarNetwork {
    /// Adds a node at `(x, y)`, returning its index.
    pub fn node(&mut self, x: f64, y: f64) -> usize {
        self.add_node([x, y])
    }

    /// A Pratt truss of `panels` square panels of side `a`: pinned at the
    /// bottom-left, on a roller at the bottom-right, bars of stiffness `k`.
    /// Bottom nodes are `0..=panels`, top nodes follow.
    pub fn pratt_truss(panels: usize, a: f64, k: f64) -> Self {
        let mut t = BarNetwork::default();
        for i in 0..=panels {
            t.node(i as f64 * a, 0.0);
        }
        for i in 0..=panels {
            t.node(i as f64 * a, a);
        }
        let top = |i: usize| panels + 1 + i;
        for i in 0..panels {
            t.bar(i, i + 1, k).bar(top(i), top(i + 1), k);
            // diagonals slope towards the centre
            if 2 * i < panels {
                t.bar(i + 1, top(i), k)
            } else {
                t.bar(i, top(i + 1), k)
            };
        }
        for i in 0..=panels {
            t.bar(i, top(i), k);
        }
        t.pin(0).hold(panels, 1);
        t
    }
}

impl BarNetwork3 {
    /// A square sheet of `n × n` nodes (spacing 1/(n−1)), triangulated
    /// with one diagonal per square of bars of stiffness 1, pinned at the
    /// adjacent corners (0, 0) and (1, 0), each node loaded by
    /// `weight / n²` downwards: flat and horizontal, where its tangent is
    /// singular out of the plane and the load is all out of it — a
    /// mechanism (a free rotation about the pins) for the solvers' hard
    /// cases. Node `(i, j)` is `j n + i`.
    pub fn hanging_sheet(n: usize, weight: f64) -> Self {
        let mut net = Self::default();
        let h = 1.0 / (n - 1) as f64;
        for j in 0..n {
            for i in 0..n {
                net.add_node([i as f64 * h, j as f64 * h, 0.0]);
            }
        }
        let id = |i: usize, j: usize| j * n + i;
        for j in 0..n {
            for i in 0..n {
                if i + 1 < n {
                    net.bar(id(i, j), id(i + 1, j), 1.0);
                }
                if j + 1 < n {
                    net.bar(id(i, j), id(i, j + 1), 1.0);
                }
                if i + 1 < n && j + 1 < n {
                    net.bar(id(i, j), id(i + 1, j + 1), 1.0);
                }
            }
        }
        net.pin(id(0, 0)).pin(id(n - 1, 0));
        let w = weight / (n * n) as f64;
        for node in 0..n * n {
            net.load(node, [0.0, 0.0, -w]);
        }
        net
    }
}
