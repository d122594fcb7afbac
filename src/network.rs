//! Plain bar networks (trusses): nodes, bars, supports and loads — the
//! framework used without any tissue.

use crate::dofs::{Constraints, DofMap};
use crate::model::{ElementSet, Model};
use crate::system::{SetupError, System};
use monolayer_elements::law::Elastic;
use monolayer_elements::{NodalBar, NodalLoad};

/// A bar between nodes `i` and `j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bar {
    /// First node.
    pub i: usize,
    /// Second node.
    pub j: usize,
    /// Stiffness `k`.
    pub k: f64,
    /// Rest length; `None` takes the initial length (a stress-free start).
    pub rest: Option<f64>,
}

/// A 2D bar network.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BarNetwork {
    /// Node positions.
    pub nodes: Vec<[f64; 2]>,
    /// Bars.
    pub bars: Vec<Bar>,
    /// Supports: `(node, component)` held at its initial value.
    pub supports: Vec<(usize, usize)>,
    /// Nodal forces.
    pub loads: Vec<(usize, [f64; 2])>,
}

impl BarNetwork {
    /// Adds a node, returning its index.
    pub fn node(&mut self, x: f64, y: f64) -> usize {
        self.nodes.push([x, y]);
        self.nodes.len() - 1
    }

    /// Adds a stress-free bar of stiffness `k` between `i` and `j`.
    pub fn bar(&mut self, i: usize, j: usize, k: f64) -> &mut Self {
        self.bars.push(Bar {
            i,
            j,
            k,
            rest: None,
        });
        self
    }

    /// The initial state vector `[x0, y0, x1, y1, …]`.
    pub fn state(&self) -> Vec<f64> {
        self.nodes.iter().flatten().copied().collect()
    }

    /// The system to solve: one group of nodal bars, one of loads.
    pub fn system(&self) -> Result<System, SetupError> {
        let nodes = self.nodes.len();
        let named = self
            .bars
            .iter()
            .flat_map(|b| [("a bar", b.i), ("a bar", b.j)])
            .chain(self.loads.iter().map(|&(i, _)| ("a load", i)))
            .chain(self.supports.iter().map(|&(i, _)| ("a support", i)));
        for (what, node) in named {
            if node >= nodes {
                return Err(SetupError::NoSuchNode { what, node, nodes });
            }
        }
        if let Some(&(node, component)) = self.supports.iter().find(|s| s.1 > 1) {
            return Err(SetupError::NoSuchComponent { node, component });
        }
        let dofs = DofMap::new(nodes);
        let mut bars = ElementSet::new("bars");
        for b in &self.bars {
            let (p, q) = (self.nodes[b.i], self.nodes[b.j]);
            let rest = b.rest.unwrap_or_else(|| (p[0] - q[0]).hypot(p[1] - q[1]));
            let d = [
                dofs.node(b.i, 0),
                dofs.node(b.i, 1),
                dofs.node(b.j, 0),
                dofs.node(b.j, 1),
            ];
            bars.push(NodalBar::new(Elastic::new(b.k, rest)), &d)?;
        }
        let mut loads = ElementSet::new("loads");
        for &(i, f) in &self.loads {
            loads.push(NodalLoad::new(f), &[dofs.node(i, 0), dofs.node(i, 1)])?;
        }
        let mut model = Model::new(dofs.len());
        model.add(bars)?.add(loads)?;
        let mut constraints = Constraints::none(dofs.len());
        for &(i, c) in &self.supports {
            constraints.fix(dofs.node(i, c));
        }
        System::new(model, constraints)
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
        t.supports.extend([(0, 0), (0, 1), (panels, 1)]);
        t
    }
}
