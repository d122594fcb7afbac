//! Wound healing (S7 of the source study): a contractile hybrid tissue
//! reaches its steady state, the central cells are ablated (their bars
//! weakened, their area terms removed, the wound-edge vertices relaxed),
//! and later the wound ring's contractility rises, closing the wound.
//!
//! **Time step.** The source gives no `Δt`. The active law with `ε_c > 0`
//! has a negative long-time stiffness under the element law `t = kε/L`: a
//! bar at its homeostatic strain pulls with `k ε_c (1 + ε_c) / l`, which
//! grows as it shortens, so the contractile steady state is reached by the
//! rest lengths (rate `γ(1 + ε_c) ≈ 1`) while the shortest vertex bars
//! keep shortening slowly. With `Δt = 1` the 50 contraction steps span 25
//! relaxation times and the shortest vertex bar collapses (0.39 → 0.002,
//! Newton stalls at step 20); with `Δt = 0.05` they span 2.5 time units
//! (the rest lengths 88–92 % of the way to homeostasis) and the protocol
//! runs through. The scene states `Δt = 0.05` explicitly.
//!
//! **Inversions.** With the source's clamp of the boundary nodes, the
//! contractile vertex network folds the row of cells next to the boundary
//! (a vertex bar lies across every interior edge, none on the boundary
//! side: those cells are pulled inward with nothing to hold them), so
//! nodal triangles invert from step 42; and the fixed topology crushes the
//! wound once `r_A` falls below ≈ 7 %. [`WoundHealing::clamped_rows`] = 2
//! clamps the outermost cells too and removes the first kind
//! (docs/STABILITY.md, "Inverted nodal triangles in S7").
//!
//! **Remodelling hysteresis.** A perturbed square grid is nearly cocircular
//! everywhere; re-triangulating from scratch flips dozens of diagonals per
//! step on deformations far below the cell size. The remodelled variants
//! therefore flip only edges violating the empty-circle condition by more
//! than 1 rad ([`TissueSpec::flip_hysteresis`]), and a cell whose ring
//! changes keeps its pressure `λ_A (A − A_0)` ([`AreaTransfer::KeepPressure`];
//! with `A_0` kept, the area force jumps at every flip near the wound and
//! the run degenerates into a storm of flips).
//!
//! **Remodelled variants.** They run through, recoil and close like the
//! fixed topology. The source's claim that the split map keeps the
//! wound-ring tension and the full map smears it does not hold robustly
//! here: over 5 seeds, remodelled once per step, the split / full ratio of
//! the mean ring tension while healing is 0.66–1.26 (mean 1.03;
//! `tests/wound.rs`, docs/STABILITY.md). Most maps are not
//! exact (mean relative equilibrium error ≈ 0.6 → 0.4): the new topology's
//! bars cannot carry every old nodal force with positive rest lengths.

mod control;
mod region;
mod schedule;
mod support;

pub use control::{Changes, WoundControl};
pub use region::{Disc, WoundRegion};
pub use schedule::RingSchedule;

use super::MAX_STEPS;
use super::stretch::MAX_GRID_NODES;
use crate::dofs::Constraints;
use crate::model::Model;
use crate::pipeline::{
    self, Hooks, Protocol, Remodel, Remodelling, Replacement, SceneError, Simulation, Solved,
    StepObserver,
};
use crate::remodel::{MapReport, RestPolicy, rebuild};
use crate::solver::NewtonOptions;
use crate::tissue::points::Centres;
use crate::tissue::{
    AreaTransfer, Energies, Network, Relaxed, Tissue, TissueLaw, TissueSpec, Wound, WoundPart,
};
use monolayer_elements::law::{BarLaw, Material};

/// The wound-healing protocol.
#[derive(Clone, Debug, PartialEq)]
pub struct WoundHealing {
    /// Grid of `grid × grid` unit squares (10: 81 cells; 20: 361).
    pub grid: usize,
    /// Node perturbation amplitude.
    pub amplitude: f64,
    /// Perturbation seed.
    pub seed: u64,
    /// The intact tissue (the wound is added at ablation).
    pub spec: TissueSpec,
    /// Steps to reach the contractile steady state before ablation.
    pub contract_steps: usize,
    /// How many cells nearest the centre are ablated (when `region` is
    /// `None`).
    pub ablated_cells: usize,
    /// The wound's centre: the `ablated_cells` cells whose nodes lie
    /// nearest it are ablated (a disc of cells anywhere in the tissue);
    /// `None`, the centroid of the nodes (the source's central wound).
    pub centre: Option<[f64; 2]>,
    /// Another choice of the ablated cells (by id, a polygon, several
    /// discs), in place of `ablated_cells` and `centre`; `None` in every
    /// built-in scene.
    pub region: Option<WoundRegion>,
    /// Stiffness factor of the wound interior.
    pub interior_stiffness: f64,
    /// Steps after ablation before the ring contractility rises.
    pub ring_delay: usize,
    /// Factor on the wound-ring vertex bars' `ε_c` from the ring phase on
    /// (when `ring_schedule` is `None`).
    pub ring_factor: f64,
    /// The factor as a function of time, in place of the step to
    /// `ring_factor` after `ring_delay` ([`WoundHealing::schedule`]);
    /// `None` in every built-in scene. `ring_delay` still marks the ring
    /// phase of the series.
    pub ring_schedule: Option<RingSchedule>,
    /// Steps after the ring contractility rises.
    pub heal_steps: usize,
    /// Rows of nodes clamped from the outer boundary: 0, none (a free
    /// boundary: the rigid modes held by a statically determinate support,
    /// which carries no force at equilibrium — the node of least `x` held
    /// in `x` and `y`, the node of largest `x` in `y`; internal forces sum
    /// to zero force and moment, so its reactions are round-off); 1, the
    /// boundary nodes (the source's "outer boundary clamped"); 2, also the nodes
    /// next to them (the outermost cells clamped: the vertex network
    /// anchored, see the module notes on inversions). The rows are those
    /// of the initial tissue and stay clamped for the whole run: a
    /// remodelled boundary does not move the clamp.
    pub clamped_rows: usize,
    /// Remodelling after every step (`None`: fixed topology).
    pub remodel: Option<Remodel>,
    /// Where the cell centres come from: the perturbed `grid × grid` grid
    /// (default), a hexagonal lattice, or a file.
    pub centres: Centres,
    /// Newton's options.
    pub newton: NewtonOptions,
    /// Who steers the run step by step, if anyone (a Python callback):
    /// not a scene-file key, `None` in every scene read or built in.
    pub control: Option<WoundControl>,
}

impl WoundHealing {
    /// S7 with the source's parameters: `k_D = 0.1`, `k_V = 2.0`,
    /// `γ_D = γ_V = 0.5`, `ε_cD = 1.0`, `ε_cV = 0.7`, `λ_A = 10`; 50 steps
    /// of contraction; 5 central cells ablated (stiffness ×0.1); 12 steps
    /// later the ring's `ε_c` ×5; 40 more steps; the outer boundary
    /// clamped. The source gives no `Δt`: here `Δt = 0.05` (see the module
    /// notes), and the ξ-penalty of relaxed vertices `λ_ξ = 1`. With
    /// remodelling, flips need an empty-circle violation of 1 rad.
    pub fn s7(grid: usize, ablated_cells: usize, remodel: Option<Remodel>) -> Self {
        let active = |gamma, eps_c| Material::Active { gamma, eps_c };
        WoundHealing {
            grid,
            amplitude: 0.1,
            seed: 1,
            spec: TissueSpec {
                nodal: Network::of(0.1, active(0.5, 1.0)),
                vertex: Network::of(2.0, active(0.5, 0.7)),
                area_penalty: 10.0,
                xi_penalty: 1.0,
                dt: 0.05,
                flip_hysteresis: if remodel.is_some() { 1.0 } else { 0.0 },
                area_transfer: AreaTransfer::KeepPressure,
                ..TissueSpec::default()
            },
            contract_steps: 50,
            ablated_cells,
            centre: None,
            region: None,
            interior_stiffness: 0.1,
            ring_delay: 12,
            ring_factor: 5.0,
            ring_schedule: None,
            heal_steps: 40,
            clamped_rows: 1,
            remodel,
            centres: Centres::Square,
            // bar tensions and area forces reach ~10 here: the residual
            // tolerance is 1e-10 relative to that force scale
            newton: NewtonOptions {
                max_iterations: 100,
                tolerances: crate::solver::Tolerances {
                    force_scale: crate::solver::ForceScale::Fixed(10.0),
                    ..crate::solver::Tolerances::source()
                },
                ..NewtonOptions::scenes()
            },
            control: None,
        }
    }

    /// The scene with every nodal-bar branch's stiffness scaled by `nodal`
    /// and every vertex-bar branch's by `vertex` (the source's "no nodal
    /// stiffness" and "no vertex stiffness" variants use 1e-6).
    pub fn with_stiffness_factors(mut self, nodal: f64, vertex: f64) -> Self {
        let scale = |net: &mut Network, f: f64| {
            net.branches.iter_mut().for_each(|b| *b = b.stiffer(f));
        };
        scale(&mut self.spec.nodal, nodal);
        scale(&mut self.spec.vertex, vertex);
        self
    }

    /// Refuses parameters no run can use, naming them: the grid (as
    /// [`Stretch::validate`](super::stretch::Stretch::validate)), the
    /// perturbation, the wound's factors and cell count, Newton's options.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |name, value: f64, why| Err(SceneError::Parameter { name, value, why });
        let nodes = Some(self.centres.count(self.grid, self.grid)).filter(|&n| n < usize::MAX);
        let file = matches!(self.centres, Centres::File { .. });
        if (!file && self.grid < 2) || nodes.is_none_or(|n| n > MAX_GRID_NODES) {
            return bad(
                "grid",
                self.grid as f64,
                "≥ 2 squares per side, at most 4e6 nodes",
            );
        }
        if !(self.amplitude.is_finite() && (0.0..0.5).contains(&self.amplitude)) {
            return bad("amplitude", self.amplitude, "in [0, 0.5)");
        }
        // an upper bound on the cells (the interior nodes); a file's cells
        // are counted on its tissue (WoundProtocol::tissue)
        let cells = match self.centres {
            Centres::Square => (self.grid - 1) * (self.grid - 1),
            Centres::Hexagonal => self.centres.count(self.grid, self.grid),
            Centres::File { .. } => usize::MAX,
        };
        match &self.region {
            Some(region) => region.validate()?,
            None if self.ablated_cells == 0 || self.ablated_cells >= cells => {
                return bad(
                    "wound.ablated_cells",
                    self.ablated_cells as f64,
                    "≥ 1 and fewer than the tissue's cells",
                );
            }
            None => {}
        }
        if let Some(c) = self.centre
            && let Some(bad_x) = c.iter().find(|x| !x.is_finite())
        {
            return bad("wound.centre_x", *bad_x, "finite (with wound.centre_y)");
        }
        if !(self.interior_stiffness.is_finite() && self.interior_stiffness >= 0.0) {
            return bad(
                "wound.interior_stiffness",
                self.interior_stiffness,
                "finite and ≥ 0",
            );
        }
        if self.clamped_rows > 3 {
            return bad(
                "wound.clamped_rows",
                self.clamped_rows as f64,
                "0 (a free boundary), 1 (the boundary nodes), 2 or 3",
            );
        }
        match &self.ring_schedule {
            Some(schedule) => schedule.validate()?,
            None if !(self.ring_factor.is_finite() && self.ring_factor > 0.0) => {
                return bad("wound.ring_factor", self.ring_factor, "finite and > 0");
            }
            None => {}
        }
        let total = self
            .contract_steps
            .checked_add(self.ring_delay)
            .and_then(|n| n.checked_add(self.heal_steps));
        if total.is_none_or(|n| n > MAX_STEPS) {
            let why = "contract_steps + ring_delay + heal_steps at most MAX_STEPS = 1e7";
            // the longest phase is at fault
            let (name, n) = [
                ("wound.contract_steps", self.contract_steps),
                ("wound.ring_delay", self.ring_delay),
                ("wound.heal_steps", self.heal_steps),
            ]
            .into_iter()
            .max_by_key(|&(_, n)| n)
            .unwrap_or(("wound.heal_steps", self.heal_steps));
            return bad(name, n as f64, why);
        }
        if self.ring_delay + self.heal_steps == 0 {
            // the ablation is at step contract_steps + 1
            let why =
                "ring_delay + heal_steps ≥ 1: the wound is ablated after the contraction steps";
            return bad("wound.heal_steps", 0.0, why);
        }
        match self.newton.first_invalid() {
            Some((name, value, why)) => bad(name, value, why),
            None => Ok(()),
        }
    }

    /// The ring factor's schedule: `ring_schedule`, or the source's step
    /// from 1 to `ring_factor` at the ring phase (the end of step
    /// `contract_steps + ring_delay`).
    pub fn schedule(&self) -> RingSchedule {
        self.ring_schedule.clone().unwrap_or_else(|| {
            let t = crate::output::step_time(self.contract_steps + self.ring_delay, self.spec.dt);
            RingSchedule::step(t, self.ring_factor)
        })
    }

    /// Total number of steps (saturating: [`WoundHealing::validate`]
    /// refuses a sum that overflows).
    pub fn steps(&self) -> usize {
        self.contract_steps
            .saturating_add(self.ring_delay)
            .saturating_add(self.heal_steps)
    }
}

/// The names of [`WoundStep::phase`]: before the ablation, after it, the
/// wound ring contracting.
pub const PHASES: &[&str] = &["contraction", "wounded", "ring"];

/// One converged step of the wound protocol.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WoundStep {
    /// Step, 1-based.
    pub step: usize,
    /// Time at its end.
    pub time: f64,
    /// 0 contraction, 1 wounded, 2 ring contracting ([`PHASES`] names
    /// them).
    pub phase: u8,
    /// Area of the ablated cells (0 before ablation).
    pub wound_area: f64,
    /// `r_A = A_wound / A_wound(t_ablation)` (NaN before ablation).
    pub wound_ratio: f64,
    /// Mean tension of the wound-ring vertex bars (0 before ablation).
    pub ring_tension: f64,
    /// Energy per network.
    pub energies: Energies,
    /// Newton iterations.
    pub iterations: usize,
    /// Numeric factorisations Newton attempted in the step
    /// ([`Solved::factorizations`](crate::pipeline::Solved::factorizations)).
    #[serde(default)]
    pub factorizations: usize,
    /// Bars born + died in the remodelling after the step.
    pub events: usize,
    /// The map of that remodelling, if any.
    pub map: Option<MapReport>,
    /// `E_D`.
    pub e_nodal: f64,
    /// `E_V`.
    pub e_vertex: f64,
    /// The smallest barycentric coordinate of the relaxed vertices
    /// (negative: one left its triangle); `None` without relaxed vertices.
    pub min_barycentric: Option<f64>,
    /// Nodal triangles inverted (or degenerate).
    pub inverted_triangles: usize,
    /// Cells with area ≤ 0.
    pub nonpositive_cells: usize,
}

/// A finished wound run.
pub struct WoundRun {
    /// The final tissue.
    pub tissue: Tissue,
    /// Its system.
    pub system: crate::system::System,
    /// Final state.
    pub state: Vec<f64>,
    /// One entry per step.
    pub steps: Vec<WoundStep>,
    /// The ablated cells.
    pub ablated: Vec<u32>,
    /// Wall time (s).
    pub seconds: f64,
    /// Of which remodelling (s).
    pub remodel_seconds: f64,
}

impl WoundRun {
    /// The mean wound-ring tension over the steps with the ring contracting
    /// (phase 2): the figure the split and full maps are compared by
    /// (docs/STABILITY.md); `None` when the protocol never got there.
    pub fn healing_ring_tension(&self) -> Option<f64> {
        mean_healing_ring_tension(&self.steps)
    }
}

/// [`WoundRun::healing_ring_tension`] of a series of steps.
pub fn mean_healing_ring_tension(steps: &[WoundStep]) -> Option<f64> {
    let ring: Vec<f64> = steps
        .iter()
        .filter(|s| s.phase == 2)
        .map(|s| s.ring_tension)
        .collect();
    (!ring.is_empty()).then(|| ring.iter().sum::<f64>() / ring.len() as f64)
}

/// `rows` as a TOML array of arrays of floats (`{:?}`: read back bit for
/// bit).
pub(crate) fn rows<'a>(rows: impl Iterator<Item = &'a [f64]>) -> String {
    let row = |r: &[f64]| {
        let xs: Vec<String> = r.iter().map(|x| format!("{x:?}")).collect();
        format!("[{}]", xs.join(", "))
    };
    format!("[{}]", rows.map(row).collect::<Vec<_>>().join(", "))
}

/// Area of the ablated cells at `u`.
fn wound_area(t: &Tissue, u: &[f64]) -> f64 {
    t.cell_areas(u)
        .iter()
        .zip(t.topology.cells())
        .filter(|(_, c)| t.is_ablated(c.node))
        .map(|(a, _)| a)
        .sum()
}

/// Mean tension of the wound-ring vertex bars (first branch).
fn ring_tension(t: &Tissue, model: &Model, u: &[f64]) -> f64 {
    let Some(&h) = t.sets.vertex.first() else {
        return 0.0;
    };
    let (mut sum, mut count) = (0.0, 0usize);
    for (bar, e) in model[h].elements().iter().zip(t.topology.interior_edges()) {
        if t.vertex_part(e.nodes) == WoundPart::Ring {
            let [i, j] = e.triangles.map(|k| k as usize);
            let (yi, yj) = (t.vertex_position(u, i), t.vertex_position(u, j));
            sum += bar.law.tension((yi[0] - yj[0]).hypot(yi[1] - yj[1]));
            count += 1;
        }
    }
    if count == 0 { 0.0 } else { sum / count as f64 }
}

/// Applies `f` to the law of every bar (of `laws`, in the builder's order)
/// whose entry of `parts` is `part`.
fn for_parts<'a>(
    laws: impl Iterator<Item = &'a mut TissueLaw>,
    parts: &[WoundPart],
    part: WoundPart,
    f: &impl Fn(&mut TissueLaw),
) {
    laws.zip(parts)
        .filter(|(_, p)| **p == part)
        .for_each(|(law, _)| f(law));
}

/// The wound protocol as the pipeline runs it.
pub struct WoundProtocol<'a> {
    scene: &'a WoundHealing,
    /// The ring factor's schedule ([`WoundHealing::schedule`]).
    schedule: RingSchedule,
    /// The ring factor a steering set ([`Changes::ring_factor`]), in
    /// place of the schedule from then on.
    steered_ring: Option<f64>,
    /// The nodes clamped: the outer rows of the initial tissue, for the
    /// whole run (a remodelled boundary does not move the clamp).
    clamped: Vec<usize>,
    ablated: Vec<u32>,
    area_at_ablation: f64,
}

impl<'a> WoundProtocol<'a> {
    /// The protocol of `scene` (validated when it builds its tissue).
    pub fn new(scene: &'a WoundHealing) -> Self {
        Self {
            scene,
            schedule: scene.schedule(),
            steered_ring: None,
            clamped: Vec::new(),
            ablated: Vec::new(),
            area_at_ablation: f64::NAN,
        }
    }

    /// The cells ablated (known once the tissue is built).
    pub fn ablated(&self) -> &[u32] {
        &self.ablated
    }

    fn ablate_at(&self) -> usize {
        self.scene.contract_steps + 1
    }

    fn ring_at(&self) -> usize {
        self.scene.contract_steps + self.scene.ring_delay + 1
    }

    /// The ring factor of step `step`: the schedule at the step's end,
    /// or what a steering set.
    fn ring_factor(&self, step: usize) -> f64 {
        self.steered_ring.unwrap_or_else(|| {
            self.schedule
                .at(crate::output::step_time(step, self.scene.spec.dt))
        })
    }
}

impl Protocol for WoundProtocol<'_> {
    type Record = WoundStep;
    type Body = Tissue;

    fn tissue(&mut self) -> Result<Tissue, SceneError> {
        let scene = self.scene;
        scene.validate()?;
        let tissue = Tissue::new(
            scene
                .centres
                .points(scene.grid, scene.grid, scene.amplitude, scene.seed),
            scene.spec.clone(),
        )?;
        let cells = tissue.topology.cells().len();
        if let Some(region) = &scene.region {
            self.ablated = region.cells(&tissue)?;
        } else if scene.ablated_cells >= cells {
            return Err(SceneError::Invalid {
                key: "wound.ablated_cells",
                why: if cells < 2 {
                    format!(
                        "the tissue has {cells} cell{} (a cell is a node enclosed by its \
                         triangles): a wound ablates some and keeps the others, it needs at \
                         least 2",
                        if cells == 1 { "" } else { "s" }
                    )
                } else {
                    format!(
                        "{} cells ablated, the tissue has {cells}: ablate at least 1 and fewer \
                         than {cells}",
                        scene.ablated_cells
                    )
                },
            });
        } else {
            self.ablated = region::nearest(&tissue, scene.ablated_cells, scene.centre);
        }
        self.clamped = support::clamped_nodes(&tissue, scene.clamped_rows);
        Ok(tissue)
    }

    fn steps(&self) -> usize {
        self.scene.steps()
    }

    fn newton(&self) -> &NewtonOptions {
        &self.scene.newton
    }

    fn remodel(&self) -> Option<Remodel> {
        self.scene.remodel
    }

    fn constraints(&self, tissue: &Tissue) -> Constraints {
        let mut c = tissue.no_constraints();
        if self.scene.clamped_rows == 0 {
            // a free boundary: `clamped` is the support [x and y, y]
            if let &[a, b] = &self.clamped[..] {
                c.fix_node(a);
                c.fix(tissue.dofs.node_dofs(b).start + 1);
            }
            return c;
        }
        self.clamped.iter().for_each(|&i| c.fix_node(i));
        c
    }

    fn begin(
        &mut self,
        step: usize,
        sim: &mut Simulation,
    ) -> Result<Option<Replacement>, SceneError> {
        let scene = self.scene;
        if let Some(control) = &scene.control {
            let changes = control.take();
            if !changes.is_empty() {
                self.steer(changes, sim)?;
            }
        }
        if step == self.ablate_at() {
            // ablate: same topology, the wound in the spec, state carried over
            let tissue = &sim.tissue;
            let mut spec = tissue.spec.clone();
            spec.wound = Wound {
                ablated: self.ablated.clone(),
                stiffness: scene.interior_stiffness,
                ring_contractility: 1.0,
            };
            spec.relaxed = Relaxed::WoundEdge;
            let wounded = Tissue::with_topology(
                tissue.nodes.clone(),
                tissue.topology.clone(),
                spec,
                tissue.area0.clone(),
            )?;
            let mut r = rebuild(
                tissue,
                sim.system.model(),
                &sim.state,
                wounded,
                RestPolicy::Refresh,
            )?;
            // surviving bars carry their old laws: weaken the interior ones
            let weaken = |law: &mut TissueLaw| law.scale_stiffness(scene.interior_stiffness);
            let t = &r.tissue;
            let nodal_parts: Vec<WoundPart> = t
                .topology
                .edges()
                .iter()
                .map(|e| t.nodal_part(e.nodes))
                .collect();
            let vertex_parts: Vec<WoundPart> = t
                .topology
                .interior_edges()
                .map(|e| t.vertex_part(e.nodes))
                .collect();
            for &h in &t.sets.nodal {
                let laws = r.model[h].elements_mut().iter_mut().map(|b| &mut b.law);
                for_parts(laws, &nodal_parts, WoundPart::Interior, &weaken);
            }
            for &h in &t.sets.vertex {
                let laws = r.model[h].elements_mut().iter_mut().map(|b| &mut b.law);
                for_parts(laws, &vertex_parts, WoundPart::Interior, &weaken);
            }
            // the ring at the schedule's factor (1 in the source's)
            let factor = self.ring_factor(step);
            if factor != 1.0 {
                r.tissue.spec.wound.ring_contractility = factor;
                let boost = |law: &mut TissueLaw| law.scale_contractility(factor);
                for &h in &r.tissue.sets.vertex {
                    let laws = r.model[h].elements_mut().iter_mut().map(|b| &mut b.law);
                    for_parts(laws, &vertex_parts, WoundPart::Ring, &boost);
                }
            }
            self.area_at_ablation = wound_area(&r.tissue, &r.state);
            return Ok(Some(Replacement {
                tissue: r.tissue,
                model: r.model,
                state: r.state,
            }));
        }
        // the ring's bars follow the schedule (the source's: ×5 once, at
        // the ring phase), new bars of a remodelling the spec's factor
        let (was, factor) = (
            sim.tissue.spec.wound.ring_contractility,
            self.ring_factor(step),
        );
        if step > self.ablate_at() && factor != was {
            sim.tissue.spec.wound.ring_contractility = factor;
            let t = &sim.tissue;
            let parts: Vec<WoundPart> = t
                .topology
                .interior_edges()
                .map(|e| t.vertex_part(e.nodes))
                .collect();
            let boost = |law: &mut TissueLaw| law.scale_contractility(factor / was);
            for &h in &t.sets.vertex {
                if let Some(bars) = sim.system.elements_mut(h) {
                    let laws = bars.iter_mut().map(|b| &mut b.law);
                    for_parts(laws, &parts, WoundPart::Ring, &boost);
                }
            }
        }
        Ok(None)
    }

    fn load(&mut self, _step: usize, _at: f64, _sim: &mut Simulation) {}

    /// The wound area at ablation (the reference of `r_A`).
    fn save(&self) -> Vec<f64> {
        vec![self.area_at_ablation]
    }

    fn restore(&mut self, saved: &[f64]) -> Result<(), SceneError> {
        match saved {
            &[area] => {
                self.area_at_ablation = area;
                Ok(())
            }
            _ => Err(SceneError::Checkpoint(format!(
                "a wound protocol saves 1 number, the checkpoint has {}",
                saved.len()
            ))),
        }
    }

    fn record(&mut self, step: usize, sim: &Simulation, solved: &Solved) -> WoundStep {
        let (tissue, model, u) = (&sim.tissue, sim.system.model(), &sim.state);
        let (ablate_at, ring_at) = (self.ablate_at(), self.ring_at());
        let area = if step >= ablate_at {
            wound_area(tissue, u)
        } else {
            0.0
        };
        let row = WoundStep {
            step,
            time: crate::output::step_time(step, tissue.spec.dt),
            phase: if step >= ring_at {
                2
            } else if step >= ablate_at {
                1
            } else {
                0
            },
            wound_area: area,
            wound_ratio: if step >= ablate_at {
                area / self.area_at_ablation
            } else {
                f64::NAN
            },
            ring_tension: ring_tension(tissue, model, u),
            energies: tissue.energies(model, u),
            iterations: solved.iterations,
            factorizations: solved.factorizations,
            events: 0,
            map: None,
            e_nodal: tissue.e_nodal(model, u, sim.system.constraints()),
            e_vertex: tissue.e_vertex(model, u),
            min_barycentric: tissue.min_barycentric(u),
            inverted_triangles: tissue.inverted_triangles(u).unwrap_or(0),
            nonpositive_cells: tissue.nonpositive_cells(u).unwrap_or(0),
        };
        if let Some(control) = &self.scene.control {
            control.publish(&row);
        }
        row
    }

    fn remodelled(&self, record: &mut WoundStep, r: &Remodelling) {
        (record.events, record.map) = (r.nodal_events + r.vertex_events, r.map.clone());
    }
}

/// Runs the protocol; `observe` sees every step (for output).
pub fn run_wound(
    scene: &WoundHealing,
    observe: &mut super::OnStep<'_, WoundStep>,
) -> Result<WoundRun, SceneError> {
    run_wound_with_hooks(scene, &mut (), observe)
}

/// Runs the protocol with the user's `hooks` (see
/// [`crate::pipeline::Hooks`]); `observe` sees every step.
pub fn run_wound_with_hooks<H: Hooks + ?Sized, O: StepObserver<WoundStep> + ?Sized>(
    scene: &WoundHealing,
    hooks: &mut H,
    observe: &mut O,
) -> Result<WoundRun, SceneError> {
    let mut protocol = WoundProtocol::new(scene);
    let run = pipeline::run(&mut protocol, hooks, observe)?;
    Ok(WoundRun {
        tissue: run.tissue,
        system: run.system,
        state: run.state,
        steps: run.steps,
        ablated: protocol.ablated,
        seconds: run.seconds,
        remodel_seconds: run.remodel_seconds,
    })
}

impl super::kind::SceneKind for WoundHealing {
    fn table(&self) -> &'static str {
        "wound"
    }

    fn validate(&self) -> Result<(), SceneError> {
        WoundHealing::validate(self)
    }

    fn steps(&self) -> usize {
        WoundHealing::steps(self)
    }

    fn describe(&self) -> String {
        match &self.region {
            None => format!("wound healing ({} ablated cells)", self.ablated_cells),
            Some(WoundRegion::Cells(ids)) => {
                format!("wound healing ({} ablated cells, by id)", ids.len())
            }
            Some(WoundRegion::Polygon(_)) => {
                "wound healing (the cells in a polygon ablated)".into()
            }
            Some(WoundRegion::Discs(d)) => format!("wound healing ({} wounds)", d.len()),
        }
    }

    fn remodels(&self) -> bool {
        self.remodel.is_some()
    }

    fn nodes(&self) -> usize {
        self.centres.count(self.grid, self.grid)
    }

    fn prepare(&self) -> Result<super::kind::Prepared, SceneError> {
        super::kind::prepared(WoundProtocol::new(self), |t| t.nodes.len())
    }

    fn run_with_hooks(&self, hooks: &mut dyn pipeline::SceneHooks) -> Result<(), SceneError> {
        run_wound_with_hooks(self, hooks, &mut ()).map(|_| ())
    }

    fn write_template(&self, w: &mut dyn super::kind::TemplateWriter) -> Result<(), String> {
        w.table("geometry");
        // (a wound scene's grid is square: no grid_y)
        w.centres(&self.centres, self.grid, None, self.amplitude, self.seed)?;
        w.tissue(&self.spec)?;
        w.table("wound");
        w.int("contract_steps", self.contract_steps);
        match &self.region {
            None => {
                w.int("ablated_cells", self.ablated_cells);
                if let Some([x, y]) = self.centre {
                    w.float("centre_x", x);
                    w.float("centre_y", y);
                }
            }
            Some(region) => {
                let key = region.key().trim_start_matches("wound.");
                w.literal(key, &region.literal());
            }
        }
        w.float("interior_stiffness", self.interior_stiffness);
        w.int("ring_delay", self.ring_delay);
        match &self.ring_schedule {
            None => w.float("ring_factor", self.ring_factor),
            Some(s) => w.literal("ring_schedule", &rows(s.points.iter().map(|p| &p[..]))),
        }
        w.int("heal_steps", self.heal_steps);
        w.int("clamped_rows", self.clamped_rows);
        w.remodel(self.remodel.as_ref());
        w.newton(&self.newton);
        Ok(())
    }

    fn last_phase(&mut self) -> Option<&mut usize> {
        Some(&mut self.heal_steps)
    }

    fn load_key(&self) -> String {
        "the wound's loading (wound.ring_factor, wound.ablated_cells)".into()
    }

    fn phases(&self) -> Vec<(&'static str, &'static str, usize)> {
        let w = (
            "wound",
            self.contract_steps,
            self.ring_delay,
            self.heal_steps,
        );
        vec![
            (w.0, "contract_steps", w.1),
            (w.0, "ring_delay", w.2),
            (w.0, "heal_steps", w.3),
        ]
    }

    fn time_step(&self) -> Option<f64> {
        Some(self.spec.dt)
    }

    fn tissue_spec(&self) -> Option<&TissueSpec> {
        Some(&self.spec)
    }

    fn run_in(&self, folder: &mut dyn super::RunFolder) {
        folder.wound(self)
    }
}
