//! A seeded 2D random fibre (Mikado) network under simple shear — the
//! floppy hard case of Newton (issue 37): below rigidity percolation a
//! network of bars that only stretch has zero-energy modes (shear modulus
//! 0), and a bending element ([`FibreBend`]) stiffens them by `κ`.
//!
//! Straight fibres of length `ℓ = 1` are placed uniformly at random (centre
//! in the box, angle in `[0, π)`) in a square box of side `L`, clipped to
//! the box and cut into bars at their crossings; each crossing is a node
//! both fibres share (a cross-link), dangling ends are kept, and the nodes
//! where fibres meet the top (`y = L`) and bottom (`y = 0`) borders are
//! clamped. A shear step moves the top border by `shear · L / steps`
//! horizontally, the bottom fixed. Crossings are found on a grid of cells of
//! side `ℓ` (each pair of fibres is tested in the cells both reach, a
//! crossing kept in the one cell it lies in): `O(n)` for `n` fibres at a
//! fixed density, 10⁵ bars in well under a second.
//!
//! Two points of one fibre closer than [`MikadoOptions::min_bar`] are
//! merged into one node (a crossing next to another, or to a fibre's end):
//! a bar of length `a` has axial stiffness `EA/a`, and a bend `κ/(ℓ̄a²)`,
//! so one bar of 10⁻⁹ would spread the tangent's spectrum over 10⁹ more
//! without changing the network's mechanics (with the default 10⁻², the
//! stiffest node block is about 10³ times a typical one). Clusters of bars connected to
//! no clamped node are dropped: they carry nothing, and each would only add
//! three rigid-body modes.

use crate::dofs::{Constraints, DofMap};
use crate::model::{ConnectivityError, ElementSet, Model};
use crate::solver::{NewtonOptions, NewtonReport, SolveError};
use crate::system::{SetupError, System};
use monolayer_elements::law::Elastic;
use monolayer_elements::{FibreBend, NodalBar};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::collections::HashSet;

/// The parameters of a Mikado network ([`Mikado::generate`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MikadoOptions {
    /// The number of fibres placed (before clipping and the removal of
    /// unclamped clusters); [`Mikado::fibres_for_bars`] estimates it from a
    /// target number of bars.
    pub fibres: usize,
    /// The box side `L` in fibre lengths (default 10).
    pub side: f64,
    /// The seed of the placement.
    pub seed: u64,
    /// The bars' axial rigidity `EA` (default 1): a bar of rest length `a`
    /// has energy `½ EA a (l/a − 1)²`, axial stiffness `EA/a`.
    pub stiffness: f64,
    /// The bending stiffness `κ` of [`FibreBend`] at every interior node of
    /// a fibre (default 0: stretching only).
    pub bending: f64,
    /// Points of a fibre closer than this (in fibre lengths, default 10⁻²)
    /// become one node.
    pub min_bar: f64,
    /// The shear of the last step: the top border moved by `shear · L`
    /// (default 0.1).
    pub shear: f64,
    /// Shear steps (default 10).
    pub steps: usize,
}

impl Default for MikadoOptions {
    fn default() -> Self {
        Self {
            fibres: 500,
            side: 10.0,
            seed: 1,
            stiffness: 1.0,
            bending: 0.0,
            min_bar: 1e-2,
            shear: 0.1,
            steps: 10,
        }
    }
}

/// Why a Mikado network could not be made.
#[derive(Debug, thiserror::Error)]
pub enum MikadoError {
    /// A parameter is out of range.
    #[error("Mikado option `{name}` = {value} is out of range (expected {why})")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// No fibre reaches one of the clamped borders: nothing to shear.
    #[error(
        "no fibre of the {fibres} placed reaches the {border} border of the box of side {side}: nothing is sheared; place more fibres"
    )]
    Unclamped {
        /// Which border.
        border: &'static str,
        /// Fibres placed.
        fibres: usize,
        /// The box side.
        side: f64,
    },
    /// The model could not be assembled.
    #[error(transparent)]
    Connectivity(#[from] ConnectivityError),
}

/// A Mikado network: nodes, bars, bends and clamped borders, ready to be
/// made a [`Model`] ([`Mikado::model`]) and sheared ([`Mikado::shear`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Mikado {
    /// The options it was made with.
    pub options: MikadoOptions,
    /// Node positions at the unsheared, stress-free start.
    pub nodes: Vec<[f64; 2]>,
    /// Bars `[i, j]`, each stress-free at the start.
    pub bars: Vec<[usize; 2]>,
    /// Bends `[i, j, k]`: consecutive nodes along a fibre, `j` interior
    /// (stress-free at the start: straight, or at the kink a merge made).
    pub bends: Vec<[usize; 3]>,
    /// The clamped nodes of the bottom border `y = 0`, ascending.
    pub bottom: Vec<usize>,
    /// The clamped nodes of the top border `y = L`, ascending.
    pub top: Vec<usize>,
    /// Cross-links (nodes where fibres cross) kept.
    pub crossings: usize,
}

/// A point of a fibre: where along it (0 and 1 at its clipped ends), and
/// which raw point it is.
#[derive(Clone, Copy)]
struct OnFibre {
    t: f64,
    point: usize,
}

/// Union–find over raw points.
struct Classes(Vec<usize>);

impl Classes {
    fn find(&mut self, mut a: usize) -> usize {
        while self.0[a] != a {
            self.0[a] = self.0[self.0[a]];
            a = self.0[a];
        }
        a
    }

    fn union(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            self.0[a.max(b)] = a.min(b);
        }
    }
}

/// Clips the segment `p + t (q − p)`, `t ∈ [0, 1]`, to the box `[0, L]²`
/// (Liang–Barsky): the parameter range kept, `None` if it misses the box.
fn clip(p: [f64; 2], q: [f64; 2], side: f64) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for c in 0..2 {
        let d = q[c] - p[c];
        for (num, den) in [(p[c], -d), (side - p[c], d)] {
            // the part with den · t ≤ num is inside
            if den == 0.0 {
                if num < 0.0 {
                    return None;
                }
            } else if den < 0.0 {
                t0 = t0.max(num / den);
            } else {
                t1 = t1.min(num / den);
            }
        }
    }
    (t1 > t0).then_some((t0, t1))
}

impl Mikado {
    /// The number of fibres that gives about `bars` bars in a box of side
    /// `side` (in fibre lengths) well above percolation, before merging:
    /// `n` unit fibres of density `ρ = n/L²` cross `2ρ/π` others each on
    /// average (clipping aside), so they make `n (1 + 2n/(πL²))` bars;
    /// solved for `n`. (At `L = 10`: 3 886 fibres for 10⁵ bars. Merging
    /// points closer than [`MikadoOptions::min_bar`] takes the bars shorter
    /// than it: with the default 10⁻², 4 000 fibres keep 70 486 bars, with
    /// 10⁻³ 95 817. Near the percolation threshold, `n ≈ 5.6 L²`, most
    /// unclamped clusters are dropped and far fewer bars are kept: 330
    /// fibres, 10³ bars by the formula, keep about 200.)
    pub fn fibres_for_bars(bars: usize, side: f64) -> usize {
        let a = 2.0 / (std::f64::consts::PI * side * side);
        let n = ((1.0 + 4.0 * a * bars as f64).sqrt() - 1.0) / (2.0 * a);
        n.round().max(1.0) as usize
    }

    /// Places the fibres and builds the network, or says which option is
    /// out of range or which border no fibre reaches.
    pub fn generate(options: &MikadoOptions) -> Result<Self, MikadoError> {
        let o = *options;
        let invalid = |name, value: f64, why| MikadoError::InvalidOption { name, value, why };
        if o.fibres == 0 {
            return Err(invalid("fibres", 0.0, "≥ 1"));
        }
        if !(o.side.is_finite() && o.side > 0.0) {
            return Err(invalid("side", o.side, "finite and > 0"));
        }
        if !(o.stiffness.is_finite() && o.stiffness > 0.0) {
            return Err(invalid("stiffness", o.stiffness, "finite and > 0"));
        }
        if !(o.bending.is_finite() && o.bending >= 0.0) {
            return Err(invalid("bending", o.bending, "finite and ≥ 0"));
        }
        if !(o.min_bar.is_finite() && o.min_bar >= 0.0 && o.min_bar < 0.5) {
            return Err(invalid("min_bar", o.min_bar, "in [0, 0.5)"));
        }
        if !(o.shear.is_finite()) {
            return Err(invalid("shear", o.shear, "finite"));
        }
        if o.steps == 0 {
            return Err(invalid("steps", 0.0, "≥ 1"));
        }
        let side = o.side;
        let mut rng = StdRng::seed_from_u64(o.seed);
        // the clipped fibres: ends p, q; which border each end is on
        // (0 free, 1 bottom, 2 top)
        let mut fibres: Vec<([f64; 2], [f64; 2])> = Vec::with_capacity(o.fibres);
        let mut points: Vec<[f64; 2]> = Vec::with_capacity(4 * o.fibres);
        let mut border: Vec<u8> = Vec::with_capacity(4 * o.fibres);
        let mut along: Vec<Vec<OnFibre>> = Vec::with_capacity(o.fibres);
        for _ in 0..o.fibres {
            let c = [rng.random::<f64>() * side, rng.random::<f64>() * side];
            let phi = rng.random::<f64>() * std::f64::consts::PI;
            let (s, co) = phi.sin_cos();
            let p = [c[0] - 0.5 * co, c[1] - 0.5 * s];
            let q = [c[0] + 0.5 * co, c[1] + 0.5 * s];
            let Some((t0, t1)) = clip(p, q, side) else {
                continue;
            };
            let at = |t: f64| [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
            let (mut a, mut b) = (at(t0), at(t1));
            let mut ends = [0u8; 2];
            for (end, x) in [&mut a, &mut b].into_iter().enumerate() {
                // an end clipped to a border lies on it exactly
                for xc in x.iter_mut() {
                    if *xc < 1e-12 * side {
                        *xc = 0.0;
                    } else if *xc > side * (1.0 - 1e-12) {
                        *xc = side;
                    }
                }
                ends[end] = if x[1] == 0.0 {
                    1
                } else if x[1] == side {
                    2
                } else {
                    0
                };
            }
            let k = points.len();
            points.extend([a, b]);
            border.extend(ends);
            along.push(vec![
                OnFibre { t: 0.0, point: k },
                OnFibre {
                    t: 1.0,
                    point: k + 1,
                },
            ]);
            fibres.push((a, b));
        }
        // crossings, on a grid of cells of side 1 (the fibre length)
        let cells = (side.ceil() as usize).max(1);
        let cell_of = |x: f64| ((x / side * cells as f64).floor().max(0.0) as usize).min(cells - 1);
        let mut grid: Vec<Vec<u32>> = vec![Vec::new(); cells * cells];
        for (f, (a, b)) in fibres.iter().enumerate() {
            let (i0, i1) = (cell_of(a[0].min(b[0])), cell_of(a[0].max(b[0])));
            let (j0, j1) = (cell_of(a[1].min(b[1])), cell_of(a[1].max(b[1])));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    grid[j * cells + i].push(f as u32);
                }
            }
        }
        for (cell, members) in grid.iter().enumerate() {
            for (x, &f) in members.iter().enumerate() {
                for &h in &members[x + 1..] {
                    let ((p, q), (r, s)) = (fibres[f as usize], fibres[h as usize]);
                    let (d, e) = ([q[0] - p[0], q[1] - p[1]], [s[0] - r[0], s[1] - r[1]]);
                    let den = d[0] * e[1] - d[1] * e[0];
                    if den == 0.0 {
                        continue;
                    }
                    let w = [r[0] - p[0], r[1] - p[1]];
                    let t = (w[0] * e[1] - w[1] * e[0]) / den;
                    let u = (w[0] * d[1] - w[1] * d[0]) / den;
                    if !(0.0..=1.0).contains(&t) || !(0.0..=1.0).contains(&u) {
                        continue;
                    }
                    let x = [p[0] + t * d[0], p[1] + t * d[1]];
                    if cell_of(x[1]) * cells + cell_of(x[0]) != cell {
                        continue;
                    }
                    let k = points.len();
                    points.push(x);
                    border.push(0);
                    along[f as usize].push(OnFibre { t, point: k });
                    along[h as usize].push(OnFibre { t: u, point: k });
                }
            }
        }
        // merge the points of a fibre closer than min_bar
        let mut classes = Classes((0..points.len()).collect());
        for (f, list) in along.iter_mut().enumerate() {
            list.sort_by(|a, b| a.t.total_cmp(&b.t));
            let (a, b) = fibres[f];
            let length = (b[0] - a[0]).hypot(b[1] - a[1]);
            for w in list.windows(2) {
                if (w[1].t - w[0].t) * length < o.min_bar {
                    classes.union(w[0].point, w[1].point);
                }
            }
        }
        let root: Vec<usize> = (0..points.len()).map(|p| classes.find(p)).collect();
        // a merged node on a border is clamped there
        let mut class_border = vec![0u8; points.len()];
        let mut class_at = vec![None::<[f64; 2]>; points.len()];
        for p in 0..points.len() {
            let r = root[p];
            if border[p] != 0 {
                class_border[r] = border[p];
                class_at[r] = Some(points[p]);
            } else if class_at[r].is_none() {
                class_at[r] = Some(points[p]);
            }
        }
        // bars and bends along each fibre, between distinct classes
        let mut bar_set = HashSet::new();
        let mut bars = Vec::new();
        let mut bends = Vec::new();
        for list in &along {
            let mut chain: Vec<usize> = list.iter().map(|x| root[x.point]).collect();
            chain.dedup();
            for w in chain.windows(2) {
                let key = (w[0].min(w[1]), w[0].max(w[1]));
                if bar_set.insert(key) {
                    bars.push([w[0], w[1]]);
                }
            }
            for w in chain.windows(3) {
                if w[0] != w[2] {
                    bends.push([w[0], w[1], w[2]]);
                }
            }
        }
        // keep the clusters that hold a clamped node
        let mut clusters = Classes((0..points.len()).collect());
        for &[a, b] in &bars {
            clusters.union(a, b);
        }
        let mut clamped = vec![false; points.len()];
        for p in 0..points.len() {
            if class_border[p] != 0 && root[p] == p {
                let c = clusters.find(p);
                clamped[c] = true;
            }
        }
        let mut id = vec![usize::MAX; points.len()];
        let mut nodes = Vec::new();
        let (mut bottom, mut top) = (Vec::new(), Vec::new());
        let mut keep = |p: usize, clusters: &mut Classes, id: &mut Vec<usize>| -> Option<usize> {
            if !clamped[clusters.find(p)] {
                return None;
            }
            if id[p] == usize::MAX {
                id[p] = nodes.len();
                nodes.push(class_at[p].unwrap_or(points[p]));
                match class_border[p] {
                    1 => bottom.push(id[p]),
                    2 => top.push(id[p]),
                    _ => {}
                }
            }
            Some(id[p])
        };
        let mut kept_bars = Vec::with_capacity(bars.len());
        for &[a, b] in &bars {
            if let (Some(i), Some(j)) = (
                keep(a, &mut clusters, &mut id),
                keep(b, &mut clusters, &mut id),
            ) {
                kept_bars.push([i, j]);
            }
        }
        let kept_bends: Vec<[usize; 3]> = bends
            .iter()
            .filter(|b| id[b[0]] != usize::MAX && id[b[1]] != usize::MAX && id[b[2]] != usize::MAX)
            .map(|b| b.map(|p| id[p]))
            .collect();
        // a crossing is a kept node met by two fibres or more
        let mut fibres_at = vec![0u32; nodes.len()];
        for list in &along {
            let mut chain: Vec<usize> = list.iter().map(|x| root[x.point]).collect();
            chain.dedup();
            chain.sort_unstable();
            chain.dedup();
            for p in chain {
                if id[p] != usize::MAX {
                    fibres_at[id[p]] += 1;
                }
            }
        }
        let crossings = fibres_at.iter().filter(|&&k| k >= 2).count();
        for (list, name) in [(&bottom, "bottom"), (&top, "top")] {
            if list.is_empty() {
                return Err(MikadoError::Unclamped {
                    border: name,
                    fibres: o.fibres,
                    side,
                });
            }
        }
        bottom.sort_unstable();
        top.sort_unstable();
        Ok(Self {
            options: o,
            nodes,
            bars: kept_bars,
            bends: kept_bends,
            bottom,
            top,
            crossings,
        })
    }

    /// The model (a set of bars, and one of bends when `κ > 0`), its
    /// stress-free start and its constraints (every clamped node held at
    /// its start).
    pub fn model(&self) -> Result<(Model, Vec<f64>, Constraints), ConnectivityError> {
        let dofs = DofMap::planar(self.nodes.len());
        let u = dofs.state(&self.nodes, 0.0);
        let length = |a: usize, b: usize| {
            let (p, q) = (self.nodes[a], self.nodes[b]);
            (p[0] - q[0]).hypot(p[1] - q[1])
        };
        let ea = self.options.stiffness;
        let mut bars = ElementSet::on("fibre bars", &dofs);
        for &[a, b] in &self.bars {
            let rest = length(a, b);
            bars.push_nodes(
                NodalBar::new(Elastic::new(ea * rest, rest)),
                &dofs,
                &[a, b],
                &[],
            )?;
        }
        let mut model = Model::new(dofs);
        model.add(bars)?;
        if self.options.bending > 0.0 {
            let mut bends = ElementSet::on("fibre bends", &dofs);
            for &[i, j, k] in &self.bends {
                let mean = 0.5 * (length(i, j) + length(j, k));
                let local: Vec<f64> = [i, j, k].iter().flat_map(|&n| self.nodes[n]).collect();
                // stress-free at the start: straight, or kinked where two
                // points of a fibre were merged
                let bend = FibreBend::at_rest(self.options.bending, mean, &local);
                bends.push_nodes(bend, &dofs, &[i, j, k], &[])?;
            }
            model.add(bends)?;
        }
        let mut constraints = dofs.constraints();
        for &i in self.bottom.iter().chain(&self.top) {
            constraints.fix_node(i);
        }
        Ok((model, u, constraints))
    }

    /// Whether a cluster of bars joins the bottom border to the top one
    /// (below connectivity percolation, `n ≈ 5.6 L²` fibres, none does:
    /// the shear then moves the clusters on the top rigidly and stores no
    /// energy).
    pub fn spans(&self) -> bool {
        let mut clusters = Classes((0..self.nodes.len()).collect());
        for &[a, b] in &self.bars {
            clusters.union(a, b);
        }
        let bottom: HashSet<usize> = self.bottom.iter().map(|&i| clusters.find(i)).collect();
        self.top.iter().any(|&i| bottom.contains(&clusters.find(i)))
    }

    /// [`Mikado::model`] as a system, with its start.
    pub fn system(&self) -> Result<(System, Vec<f64>), SetupError> {
        let (model, u, constraints) = self.model()?;
        Ok((System::new(model, constraints)?, u))
    }

    /// Prescribes shear step `step` (0 the start, [`MikadoOptions::steps`]
    /// the last) to `system`: every top node at its start moved by
    /// `shear · L · step/steps` in `x`.
    pub fn shear(&self, system: &mut System, step: usize) -> Result<(), SetupError> {
        let o = &self.options;
        let dx = o.shear * o.side * step as f64 / o.steps as f64;
        for &i in &self.top {
            let d = system.model().dofs().node(i, 0);
            system.prescribe(d, self.nodes[i][0] + dx)?;
        }
        Ok(())
    }
}

/// One shear step of [`Mikado::run`]: Newton's report or why it failed.
#[derive(Clone, Debug, PartialEq)]
pub struct ShearStep {
    /// The step, 1 to [`MikadoOptions::steps`].
    pub step: usize,
    /// How its solve ended.
    pub outcome: Result<NewtonReport, SolveError>,
}

impl Mikado {
    /// Shears `system` (made by [`Mikado::system`]) from `u` step by step
    /// with `options`, each step from the last one's state, committing each
    /// converged one. A step that ends at the round-off floor of a floppy
    /// network ([`SolveError::Unresolved`]: the forces left below what
    /// `f64` resolves, the network relaxed through its zero modes) is
    /// committed and the shear goes on; after any other failure it stops
    /// (the state at the last accepted iterate).
    pub fn run(
        &self,
        system: &mut System,
        u: &mut [f64],
        options: &NewtonOptions,
    ) -> Result<Vec<ShearStep>, SetupError> {
        let mut steps = Vec::with_capacity(self.options.steps);
        for step in 1..=self.options.steps {
            self.shear(system, step)?;
            let outcome = system.solve(u, options, &mut ());
            let failed =
                matches!(outcome, Err(ref e) if !matches!(e, SolveError::Unresolved { .. }));
            if !failed {
                system.commit(u);
            }
            steps.push(ShearStep { step, outcome });
            if failed {
                break;
            }
        }
        Ok(steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_network_of_a_thousand_bars_is_cut_at_its_crossings() {
        // 500 fibres in a box of side 10: 1 532 bars kept (seed 1)
        let o = MikadoOptions {
            fibres: 500,
            ..MikadoOptions::default()
        };
        let net = Mikado::generate(&o).unwrap();
        let bars = net.bars.len();
        assert!((1300..=1800).contains(&bars), "{bars} bars");
        // every bar is at least min_bar long, inside the box
        for &[a, b] in &net.bars {
            let (p, q) = (net.nodes[a], net.nodes[b]);
            assert!((p[0] - q[0]).hypot(p[1] - q[1]) >= 0.9 * o.min_bar);
        }
        for p in &net.nodes {
            assert!(p.iter().all(|&x| (0.0..=10.0).contains(&x)), "{p:?}");
        }
        for &i in &net.bottom {
            assert_eq!(net.nodes[i][1], 0.0);
        }
        for &i in &net.top {
            assert_eq!(net.nodes[i][1], 10.0);
        }
        // each crossing joins two bars of each fibre: with c crossings and
        // fibres cut at them, bends = bars − fibres kept ≥ crossings
        assert!(net.crossings > 200, "{} crossings", net.crossings);
        assert!(
            net.bends.len() >= net.crossings,
            "{} bends",
            net.bends.len()
        );
        // the same seed makes the same network, another seed another
        assert_eq!(Mikado::generate(&o).unwrap(), net);
        let other = Mikado::generate(&MikadoOptions { seed: 2, ..o }).unwrap();
        assert_ne!(other.nodes, net.nodes);
    }

    #[test]
    fn bad_options_and_an_empty_border_are_named() {
        let bad = MikadoOptions {
            bending: -1.0,
            ..MikadoOptions::default()
        };
        let e = Mikado::generate(&bad).unwrap_err().to_string();
        assert!(e.contains("`bending` = -1"), "{e}");
        let few = MikadoOptions {
            fibres: 1,
            side: 100.0,
            ..MikadoOptions::default()
        };
        let e = Mikado::generate(&few).unwrap_err().to_string();
        assert!(e.contains("place more fibres"), "{e}");
    }
}
