//! `monolayer bench --local-map`: the local Equilibrium-Preserving Map
//! against the global one (issue #38, item 4), on the same input — the
//! first remodelled step of S5 remodelled (`s5-remodel`: full map, no
//! areas) on the perturbed `m × m` grid, its committed state
//! re-triangulated, then mapped globally and locally with 1–4 rings from
//! the same transferred model (its state put back between maps):
//!
//! * the bar-force difference from the global map, largest and RMS, over
//!   the mean bar force of the global map (every nodal and vertex bar);
//! * both maps' relative force error and time, best of the repeats;
//! * the remodelling work of the step with the local map at the default
//!   rings — re-triangulation with the transfer (`remesh`), the map, the
//!   new system on the previous one's ordering (`System::rebuilt_in`, in
//!   fresh memory: a run hands its factor's storage on) — against one full
//!   Newton iteration on the new system (assembly, factorisation, solve,
//!   line search).
//!
//! `--quick`: 10³ and 10⁴ cells; otherwise also 10⁵.

use super::Table;
use super::driver::best_of;
use monolayer::model::Model;
use monolayer::pipeline::{Hooks, Remodel};
use monolayer::remodel::{
    EquilibriumMap, MapNetworks, MapReport, MapScope, MapTargets, MapVariant, RestPolicy,
    bar_forces, changed_nodes, remesh,
};
use monolayer::scenes::stretch::{Stretch, grips, run_stretch_with_hooks};
use monolayer::solver::{FactorStorage, NewtonOptions};
use monolayer::system::System;
use monolayer::tissue::Tissue;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::time::Instant;

/// Rings compared.
const RINGS: [usize; 4] = [1, 2, 3, 4];

/// One map of the step's input.
struct Mapped {
    report: MapReport,
    seconds: f64,
    forces: Vec<f64>,
}

/// One size.
struct SizeRow {
    cells: usize,
    bars: usize,
    events: usize,
    global: Mapped,
    local: Vec<(usize, Mapped)>,
    remesh: f64,
    rebuild: f64,
    iteration: f64,
    default_map: f64,
}

/// Maps the transferred model `model` (put back to `saved` first) with
/// `scope`, best of `repeats`.
#[allow(clippy::too_many_arguments)]
fn map_once(
    tissue: &Tissue,
    model: &mut Model,
    saved: &[monolayer::model::SetState],
    state: &[f64],
    targets: &MapTargets,
    changed: &[usize],
    scope: MapScope,
    repeats: usize,
) -> Result<Mapped, String> {
    let mut best = f64::INFINITY;
    let mut report = None;
    for _ in 0..repeats.max(1) {
        model.restore_state(saved).map_err(|e| e.to_string())?;
        let t = Instant::now();
        let r = EquilibriumMap::new()
            .map_in(
                &tissue.sets,
                model,
                state,
                targets,
                MapNetworks::Full,
                MapVariant::Consistent,
                scope,
                changed,
            )
            .map_err(|e| e.to_string())?;
        best = best.min(t.elapsed().as_secs_f64());
        report = Some(r);
    }
    let forces = bar_forces(&tissue.sets, model, state).map_err(|e| e.to_string())?;
    Ok(Mapped {
        report: report.expect("one map"),
        seconds: best,
        forces,
    })
}

/// Measures the first remodelled step of one run, in its
/// [`Hooks::after_step`]: the committed state re-triangulated and mapped
/// every way, then the run ends.
struct Measure {
    scene: Stretch,
    repeats: usize,
    row: Option<Result<SizeRow, String>>,
}

impl Hooks for Measure {
    fn after_step(
        &mut self,
        _step: usize,
        tissue: &Tissue,
        system: &System,
        state: &[f64],
    ) -> ControlFlow<()> {
        let row = self.measure(tissue, system, state);
        match row {
            Ok(None) => ControlFlow::Continue(()),
            Ok(Some(row)) => {
                self.row = Some(Ok(row));
                ControlFlow::Break(())
            }
            Err(e) => {
                self.row = Some(Err(e));
                ControlFlow::Break(())
            }
        }
    }
}

impl Hooks<Tissue<3>> for Measure {}
impl Hooks<monolayer::aggregate::Aggregate> for Measure {}

impl Measure {
    /// `None` when the step changes no edge.
    fn measure(
        &self,
        tissue: &Tissue,
        system: &System,
        u: &[f64],
    ) -> Result<Option<SizeRow>, String> {
        let repeats = self.repeats;
        // the committed step, as the run commits it: a copy of its model
        let mut old = Tissue::with_topology(
            tissue.nodes.clone(),
            tissue.topology.clone(),
            tissue.spec.clone(),
            tissue.area0.clone(),
        )
        .map_err(|e| e.to_string())?;
        let mut model = old.build_model_at(u).map_err(|e| e.to_string())?;
        model
            .restore_state(&system.model().save_state())
            .map_err(|e| e.to_string())?;
        model.commit(u);
        let targets = MapTargets::record(&old, &model, u);
        let (remesh_seconds, r) = best_of(repeats, || remesh(&old, &model, u, RestPolicy::Refresh));
        let Some(mut r) = r.map_err(|e| e.to_string())? else {
            return Ok(None);
        };
        let changed = changed_nodes(&r.diff);
        let saved = r.model.save_state();
        let mut map = |scope| {
            map_once(
                &r.tissue,
                &mut r.model,
                &saved,
                &r.state,
                &targets,
                &changed,
                scope,
                repeats,
            )
        };
        let global = map(MapScope::Global)?;
        let mut local = Vec::new();
        for rings in RINGS {
            local.push((rings, map(MapScope::Local { rings })?));
        }
        // the run's step: the default local map, the new system, one iteration
        let default_map = map(MapScope::LOCAL)?.seconds;
        let constraints = grips(&self.scene, &r.tissue).0;
        let t = Instant::now();
        let mut new = System::rebuilt_in(r.model, constraints, system, FactorStorage::default())
            .map_err(|e| e.to_string())?;
        let rebuild = t.elapsed().as_secs_f64();
        let options = NewtonOptions {
            max_iterations: 1,
            ..self.scene.newton.clone()
        };
        // the mapped state is in equilibrium already: a small non-affine
        // push of every node makes the iteration happen (assembly,
        // factorisation, solve, line search)
        let mut state = r.state.clone();
        for (d, x) in state.iter_mut().enumerate().take(2 * r.tissue.nodes.len()) {
            *x += 1e-4 * (d as f64).sin();
        }
        let t = Instant::now();
        // one iteration: it does not converge, and is not meant to
        let _ = new.solve(&mut state, &options, &mut ());
        let iteration = t.elapsed().as_secs_f64();
        Ok(Some(SizeRow {
            cells: r.tissue.topology.cells().len(),
            bars: global.forces.len(),
            events: r.nodal_events + r.vertex_events,
            global,
            local,
            remesh: remesh_seconds,
            rebuild,
            iteration,
            default_map,
        }))
    }
}

/// Measures one size (`m × m` squares): S5 remodelled run to its first
/// remodelled step.
fn size_row(m: usize, repeats: usize) -> Result<SizeRow, String> {
    let mut scene = Stretch::s5(1.0, 0.1, 0.0);
    scene.grid = m;
    scene.remodel = Some(Remodel {
        policy: RestPolicy::Refresh,
        map: Some((MapNetworks::Full, MapVariant::Consistent)),
        scope: MapScope::Global,
    });
    let mut measure = Measure {
        scene: scene.clone(),
        repeats,
        row: None,
    };
    run_stretch_with_hooks(&scene, &mut measure, &mut ()).map_err(|e| e.to_string())?;
    measure
        .row
        .unwrap_or_else(|| Err(format!("m = {m}: no step changed the topology")))
}

/// The largest and RMS difference of `a` from `b`, over the mean `|b|`.
fn difference(a: &[f64], b: &[f64]) -> (f64, f64) {
    let mean = b.iter().map(|x| x.abs()).sum::<f64>() / b.len().max(1) as f64;
    let (max, sq) = a.iter().zip(b).fold((0.0f64, 0.0), |(m, s), (x, y)| {
        let d = (x - y).abs();
        (m.max(d), s + d * d)
    });
    (max / mean, (sq / b.len().max(1) as f64).sqrt() / mean)
}

/// The section's text.
pub fn local_map_report(quick: bool) -> String {
    let sizes: &[(usize, usize)] = if quick {
        &[(31, 3), (100, 2)]
    } else {
        &[(31, 3), (100, 2), (316, 1)]
    };
    let mut s = String::new();
    let command = if quick {
        "cargo run --release -- bench --local-map --quick"
    } else {
        "cargo run --release -- bench --local-map"
    };
    let _ = writeln!(
        s,
        "## The local map against the global one (S5 remodelled)\n"
    );
    let _ = writeln!(
        s,
        "_Reproduce: `{command}` · input: the first remodelled step of S5 remodelled (full map) \
         on the perturbed m × m grid; every map from the same transferred model · force \
         differences over the global map's mean bar force · times best of the repeats_\n"
    );
    let table = Table::new(
        &mut s,
        &[
            "cells",
            "bars",
            "events",
            "rings",
            "bars mapped",
            "largest Δf / f̄",
            "RMS Δf / f̄",
            "error (local)",
            "error (global)",
            "map local (s)",
            "map global (s)",
            "local / global",
        ],
        "rrrrrrrrrrrr",
    );
    let mut rows = Vec::new();
    for &(m, repeats) in sizes {
        match size_row(m, repeats) {
            Ok(row) => {
                for (rings, l) in &row.local {
                    let (max, rms) = difference(&l.forces, &row.global.forces);
                    let _ = writeln!(
                        s,
                        "| {} | {} | {} | {rings}{} | {} | {max:.2e} | {rms:.2e} | {:.1e} | {:.1e} | {:.4} | {:.4} | {:.3} |",
                        row.cells,
                        row.bars,
                        row.events,
                        l.report
                            .rings
                            .map_or(" (all bars)".into(), |r| if r == *rings {
                                String::new()
                            } else {
                                format!(" → {r}")
                            }),
                        l.report.bars,
                        l.report.error_after,
                        row.global.report.error_after,
                        l.seconds,
                        row.global.seconds,
                        l.seconds / row.global.seconds,
                    );
                }
                rows.push(row);
            }
            Err(e) => {
                let _ = table.error(&mut s, format!("m = {m}: {e}"));
                return s;
            }
        }
    }
    let _ = writeln!(
        s,
        "\n*The remodelling step with the local map* ({} rings): re-triangulation and transfer \
         (`remesh`), the map, the new system (`System::rebuilt_in`), against one full Newton \
         iteration on the new system:\n",
        MapScope::DEFAULT_RINGS
    );
    let _ = Table::new(
        &mut s,
        &[
            "cells",
            "remesh (s)",
            "map (s)",
            "new system (s)",
            "remodelling (s)",
            "one iteration (s)",
            "remodelling / iteration",
            "with the global map",
        ],
        "rrrrrrrr",
    );
    for row in &rows {
        let work = row.remesh + row.default_map + row.rebuild;
        let global = row.remesh + row.global.seconds + row.rebuild;
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.2}× | {:.2}× |",
            row.cells,
            row.remesh,
            row.default_map,
            row.rebuild,
            work,
            row.iteration,
            work / row.iteration,
            global / row.iteration,
        );
    }
    s
}
