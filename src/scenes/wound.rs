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
//! **Remodelling hysteresis.** A perturbed square grid is nearly cocircular
//! everywhere; re-triangulating from scratch flips dozens of diagonals per
//! step on deformations far below the cell size. The remodelled variants
//! therefore flip only edges violating the empty-circle condition by more
//! than 1 rad ([`TissueSpec::flip_hysteresis`]), and a cell whose ring
//! changes keeps its pressure `λ_A (A − A_0)` ([`AreaTransfer::KeepPressure`];
//! with `A_0` kept, the area force jumps at every flip near the wound and
//! the run degenerates into a storm of flips).
//!
//! **Remodelled variants.** They run through and recoil like the fixed
//! topology; with the bounded consistent map the split map keeps the mean
//! wound-ring tension while healing ≈ 1.2× the full map's, and the full
//! map's wound closes more slowly (r_A ends ≈ 47 % against ≈ 8 %), as a
//! smeared ring tension would. Most maps are still not exact (mean relative equilibrium
//! error ≈ 0.6 → 0.4): the new topology's bars cannot carry every old
//! nodal force with positive rest lengths.

use super::stretch::{MAX_GRID_NODES, Remodel, SceneError};
use crate::dofs::Constraints;
use crate::model::Model;
use crate::remodel::{MapReport, RestPolicy, rebuild};
use crate::solver::NewtonOptions;
use crate::system::System;
use crate::tissue::points::perturbed_grid;
use crate::tissue::{
    AreaTransfer, Energies, Network, Relaxed, Tissue, TissueLaw, TissueSpec, Wound, WoundPart, sets,
};
use monolayer_elements::law::{BarLaw, Material};
use monolayer_elements::{NodalBar, VertexBar};
use std::time::Instant;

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
    /// How many cells nearest the centre are ablated.
    pub ablated_cells: usize,
    /// Stiffness factor of the wound interior.
    pub interior_stiffness: f64,
    /// Steps after ablation before the ring contractility rises.
    pub ring_delay: usize,
    /// Factor on the wound-ring vertex bars' `ε_c`.
    pub ring_factor: f64,
    /// Steps after the ring contractility rises.
    pub heal_steps: usize,
    /// Remodelling after every step (`None`: fixed topology).
    pub remodel: Option<Remodel>,
    /// Newton's options.
    pub newton: NewtonOptions,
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
            interior_stiffness: 0.1,
            ring_delay: 12,
            ring_factor: 5.0,
            heal_steps: 40,
            remodel,
            // bar tensions and area forces reach ~10 here: the residual
            // tolerance is 1e-10 relative to that force scale
            newton: NewtonOptions {
                max_iterations: 100,
                force_scale: 10.0,
                ..NewtonOptions::default()
            },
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
        let nodes = self.grid.checked_add(1).and_then(|a| a.checked_mul(a));
        if self.grid < 2 || nodes.is_none_or(|n| n > MAX_GRID_NODES) {
            return bad(
                "grid",
                self.grid as f64,
                "≥ 2 squares per side, at most 4e6 nodes",
            );
        }
        if !(self.amplitude.is_finite() && (0.0..0.5).contains(&self.amplitude)) {
            return bad("amplitude", self.amplitude, "in [0, 0.5)");
        }
        let cells = (self.grid - 1) * (self.grid - 1);
        if self.ablated_cells == 0 || self.ablated_cells >= cells {
            return bad(
                "wound.ablated_cells",
                self.ablated_cells as f64,
                "≥ 1 and fewer than the tissue's cells",
            );
        }
        if !(self.interior_stiffness.is_finite() && self.interior_stiffness >= 0.0) {
            return bad(
                "wound.interior_stiffness",
                self.interior_stiffness,
                "finite and ≥ 0",
            );
        }
        if !(self.ring_factor.is_finite() && self.ring_factor > 0.0) {
            return bad("wound.ring_factor", self.ring_factor, "finite and > 0");
        }
        match self.newton.first_invalid() {
            Some((name, value, why)) => bad(name, value, why),
            None => Ok(()),
        }
    }

    /// Total number of steps.
    pub fn steps(&self) -> usize {
        self.contract_steps + self.ring_delay + self.heal_steps
    }
}

/// One converged step of the wound protocol.
#[derive(Clone, Debug, PartialEq)]
pub struct WoundStep {
    /// Step, 1-based.
    pub step: usize,
    /// Time at its end.
    pub time: f64,
    /// 0 contraction, 1 wounded, 2 ring contracting.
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
    /// Bars born + died in the remodelling after the step.
    pub events: usize,
    /// The map of that remodelling, if any.
    pub map: Option<MapReport>,
    /// `E_D`.
    pub e_nodal: f64,
    /// `E_V`.
    pub e_vertex: f64,
}

/// A finished wound run.
pub struct WoundRun {
    /// The final tissue.
    pub tissue: Tissue,
    /// Its system.
    pub system: System,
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

fn clamp_boundary(t: &Tissue) -> Constraints {
    let mut c = t.no_constraints();
    t.boundary_nodes().into_iter().for_each(|i| c.fix_node(i));
    c
}

/// The `k` cells nearest the centroid of the nodes.
fn central_cells(t: &Tissue, k: usize) -> Vec<u32> {
    let n = t.nodes.len() as f64;
    let c = t
        .nodes
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    let mut cells: Vec<u32> = t.topology.cells().iter().map(|c| c.node).collect();
    let d = |i: u32| {
        let p = t.nodes[i as usize];
        (p[0] - c[0]).hypot(p[1] - c[1])
    };
    cells.sort_by(|&a, &b| d(a).total_cmp(&d(b)));
    cells.truncate(k);
    cells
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
    let Some(set) = model.set::<VertexBar<TissueLaw>>(sets::VERTEX) else {
        return 0.0;
    };
    let (mut sum, mut count) = (0.0, 0usize);
    for (bar, e) in set.elements().iter().zip(t.topology.interior_edges()) {
        if t.vertex_part(e.nodes) == WoundPart::Ring {
            let [i, j] = e.triangles.map(|k| k as usize);
            let (yi, yj) = (t.vertex_position(u, i), t.vertex_position(u, j));
            sum += bar.law.tension((yi[0] - yj[0]).hypot(yi[1] - yj[1]));
            count += 1;
        }
    }
    if count == 0 { 0.0 } else { sum / count as f64 }
}

/// Applies `f` to the law of every bar of type `E` (all branches of the
/// network `base`) whose part is `part`; `parts` holds one entry per bar in
/// the order the builder made them.
fn for_bars<E: monolayer_elements::Element + 'static>(
    model: &mut Model,
    base: &str,
    parts: &[WoundPart],
    part: WoundPart,
    law: impl Fn(&mut E) -> &mut TissueLaw,
    f: impl Fn(&mut TissueLaw),
) {
    for b in 0.. {
        let Some(set) = model.set_mut::<E>(&sets::branch(base, b)) else {
            break;
        };
        for (bar, p) in set.elements_mut().iter_mut().zip(parts) {
            if *p == part {
                f(law(bar));
            }
        }
    }
}

/// Applies `f` to the law of every vertex bar (all branches) in `part`.
fn for_vertex_bars(t: &Tissue, model: &mut Model, part: WoundPart, f: impl Fn(&mut TissueLaw)) {
    let parts: Vec<WoundPart> = t
        .topology
        .interior_edges()
        .map(|e| t.vertex_part(e.nodes))
        .collect();
    for_bars(
        model,
        sets::VERTEX,
        &parts,
        part,
        |b: &mut VertexBar<TissueLaw>| &mut b.law,
        f,
    );
}

/// Applies `f` to the law of every nodal bar (all branches) in `part`.
fn for_nodal_bars(t: &Tissue, model: &mut Model, part: WoundPart, f: impl Fn(&mut TissueLaw)) {
    let parts: Vec<WoundPart> = t
        .topology
        .edges()
        .iter()
        .map(|e| t.nodal_part(e.nodes))
        .collect();
    for_bars(
        model,
        sets::NODAL,
        &parts,
        part,
        |b: &mut NodalBar<TissueLaw>| &mut b.law,
        f,
    );
}

/// Runs the protocol; `observe` sees every converged step (for output).
pub fn run_wound(
    scene: &WoundHealing,
    observe: &mut super::StepObserver<'_, WoundStep>,
) -> Result<WoundRun, SceneError> {
    scene.validate()?;
    let started = Instant::now();
    let mut remodel_seconds = 0.0;
    let mut tissue = Tissue::new(
        perturbed_grid(scene.grid, scene.amplitude, scene.seed),
        scene.spec.clone(),
    )?;
    let ablated = central_cells(&tissue, scene.ablated_cells);
    let mut u = tissue.initial_state();
    let mut system = System::new(tissue.build_model()?, clamp_boundary(&tissue))?;
    let mut mapper = crate::remodel::EquilibriumMap::new();
    let (ablate_at, ring_at) = (
        scene.contract_steps + 1,
        scene.contract_steps + scene.ring_delay + 1,
    );
    let mut area_at_ablation = f64::NAN;
    let mut steps = Vec::with_capacity(scene.steps());
    for step in 1..=scene.steps() {
        if step == ablate_at {
            // ablate: same topology, the wound in the spec, state carried over
            let mut spec = tissue.spec.clone();
            spec.wound = Wound {
                ablated: ablated.clone(),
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
            let mut r = rebuild(&tissue, &system.model, &u, wounded, RestPolicy::Refresh)?;
            // surviving bars carry their old laws: weaken the interior ones
            let weaken = |law: &mut TissueLaw| law.scale_stiffness(scene.interior_stiffness);
            for_nodal_bars(&r.tissue, &mut r.model, WoundPart::Interior, weaken);
            for_vertex_bars(&r.tissue, &mut r.model, WoundPart::Interior, weaken);
            area_at_ablation = wound_area(&r.tissue, &r.state);
            system = System::new(r.model, clamp_boundary(&r.tissue))?;
            (tissue, u) = (r.tissue, r.state);
        }
        if step == ring_at {
            tissue.spec.wound.ring_contractility = scene.ring_factor;
            for_vertex_bars(&tissue, &mut system.model, WoundPart::Ring, |law| {
                law.scale_contractility(scene.ring_factor)
            });
        }
        let report = system
            .solve(&mut u, &scene.newton, &mut ())
            .map_err(|source| SceneError::Solve { step, source })?;
        let area = if step >= ablate_at {
            wound_area(&tissue, &u)
        } else {
            0.0
        };
        let mut record = WoundStep {
            step,
            time: step as f64 * tissue.spec.dt,
            phase: if step >= ring_at {
                2
            } else if step >= ablate_at {
                1
            } else {
                0
            },
            wound_area: area,
            wound_ratio: if step >= ablate_at {
                area / area_at_ablation
            } else {
                f64::NAN
            },
            ring_tension: ring_tension(&tissue, &system.model, &u),
            energies: tissue.energies(&system.model, &u),
            iterations: report.iterations,
            events: 0,
            map: None,
            e_nodal: tissue.e_nodal(&system.model, &u, &system.constraints),
            e_vertex: tissue.e_vertex(&system.model, &u),
        };
        observe(&tissue, &system.model, &u, &record);
        system.model.commit(&u);
        if let Some(remodel) = &scene.remodel {
            let t = Instant::now();
            if let Some(r) = remodel.after_step(&tissue, &system.model, &u, step, &mut mapper)? {
                (record.events, record.map) = (r.nodal_events + r.vertex_events, r.map);
                system = System::rebuilt(r.model, clamp_boundary(&r.tissue), &system)?;
                (tissue, u) = (r.tissue, r.state);
            }
            remodel_seconds += t.elapsed().as_secs_f64();
        }
        steps.push(record);
    }
    Ok(WoundRun {
        tissue,
        system,
        state: u,
        steps,
        ablated,
        seconds: started.elapsed().as_secs_f64(),
        remodel_seconds,
    })
}
