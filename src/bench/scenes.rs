//! Scene-level benchmarks on S5/S6/S7 (81 cells): the tangent path of a
//! whole run (hand, AD, full AD, finite-difference Jacobians), Newton's
//! tolerance (S5 and S7), ξ-relaxation, the Equilibrium-Preserving Map, and the
//! replica of the source's run-time table 4.2.

use super::driver::{Split, Tangent, TimedSystem, best_of};
use monolayer::pipeline::Remodel;
use monolayer::remodel::{MapNetworks, MapVariant, RestPolicy};
use monolayer::scenes::stretch::{Stretch, StretchRun, run_stretch};
use monolayer::scenes::wound::{WoundHealing, run_wound};
use monolayer::solver::{LinearOptions, LinearStats};
use monolayer::tissue::points::perturbed_grid;
use monolayer::tissue::{AreaTransfer, Tissue};
use monolayer_elements::EvalPath;
use std::time::Instant;

/// A fixed-topology stretch run through the instrumented driver.
#[derive(Clone, Copy, Debug, Default)]
pub struct StretchTiming {
    /// Wall time of the run, tissue build included (s).
    pub seconds: f64,
    /// Newton iterations over all steps.
    pub iterations: usize,
    /// Final reaction.
    pub reaction: f64,
    /// Assembly and line-search time over all steps.
    pub split: Split,
    /// Linear-solver time over all steps.
    pub linear: LinearStats,
    /// Unknowns (free DOFs).
    pub dofs: usize,
    /// FD colours (0 unless coloured FD).
    pub colours: usize,
}

/// Runs `scene` (fixed topology, grips on rollers) with the tangent
/// `tangent`, timing every stage — the same loading as
/// [`run_stretch`], re-implemented on the instrumented driver.
pub fn timed_stretch(scene: &Stretch, tangent: Tangent) -> Result<StretchTiming, String> {
    if scene.remodel.is_some() || scene.clamped {
        return Err("timed_stretch: fixed topology, rollers only".into());
    }
    let started = Instant::now();
    let mut tissue = Tissue::new(
        perturbed_grid(scene.grid, scene.amplitude, scene.seed),
        scene.spec.clone(),
    )
    .map_err(|e| e.to_string())?;
    // the stretch scene's own grips (rollers: checked above)
    let (constraints, _, right) = monolayer::scenes::stretch::grips(scene, &tissue);
    let mut u = tissue.initial_state();
    let x0: Vec<f64> = right.iter().map(|&i| u[tissue.dofs.node(i, 0)]).collect();
    let model = tissue.build_model().map_err(|e| e.to_string())?;
    let mut sys = TimedSystem::new(model, &constraints, LinearOptions::default())?;
    let mut out = StretchTiming {
        dofs: sys.assembler.free().len(),
        ..Default::default()
    };
    let width = scene.grid as f64;
    for step in 1..=scene.steps + scene.hold_steps {
        let fraction = step.min(scene.steps) as f64 / scene.steps.max(1) as f64;
        for (&i, &x) in right.iter().zip(&x0) {
            u[tissue.dofs.node(i, 0)] = x + scene.stretch * width * fraction;
        }
        let s = sys
            .solve(&mut u, &scene.newton, tangent)
            .map_err(|e| format!("step {step}: {e}"))?;
        out.iterations += s.report.iterations;
        out.split.assembly += s.split.assembly;
        out.split.line_search += s.split.line_search;
        out.split.assemblies += s.split.assemblies;
        out.linear.factor_seconds += s.linear.factor_seconds;
        out.linear.solve_seconds += s.linear.solve_seconds;
        out.linear.factorizations += s.linear.factorizations;
        sys.model.commit(&u);
        if step == scene.steps + scene.hold_steps {
            out.reaction = tissue.reaction_x(&sys.residual(&u), &right);
        }
    }
    if tangent == Tangent::ColouredFiniteDifference {
        out.colours = super::driver::distance2_colouring(sys.assembler.pattern()).len();
    }
    out.seconds = started.elapsed().as_secs_f64();
    Ok(out)
}

/// Best of `repeats` instrumented runs (by wall time).
pub fn best_timed(
    scene: &Stretch,
    tangent: Tangent,
    repeats: usize,
) -> Result<StretchTiming, String> {
    let mut best: Option<StretchTiming> = None;
    for _ in 0..repeats.max(1) {
        let t = timed_stretch(scene, tangent)?;
        if best.is_none_or(|b| t.seconds < b.seconds) {
            best = Some(t);
        }
    }
    best.ok_or_else(|| "no run".into())
}

/// Best of `repeats` plain runs: wall time and the last run.
pub fn best_run(scene: &Stretch, repeats: usize) -> Result<(f64, StretchRun), String> {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let run = run_stretch(scene).map_err(|e| e.to_string())?;
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(run);
    }
    Ok((best, last.ok_or("no run")?))
}

/// The default S5 of the command line (`monolayer run s5`): `k_D = 1`,
/// `k_V = 0.1`, `λ_A = 5`, 30 % in `steps` steps.
pub fn s5(steps: usize) -> Stretch {
    let mut s = Stretch::s5(1.0, 0.1, 5.0);
    s.steps = steps;
    s
}

/// One row of the tangent-path table.
#[derive(Clone, Debug)]
pub struct PathRow {
    /// How the tangent was obtained.
    pub label: &'static str,
    /// The run.
    pub timing: StretchTiming,
}

/// S5 with every tangent path.
pub fn tangent_paths(steps: usize, repeats: usize, fd: bool) -> Vec<Result<PathRow, String>> {
    let scene = s5(steps);
    let mut cases = vec![
        ("hand (EvalPath::Fast)", Tangent::Elements(EvalPath::Fast)),
        ("AD (EvalPath::Ad)", Tangent::Elements(EvalPath::Ad)),
        (
            "full AD (EvalPath::FullAd)",
            Tangent::Elements(EvalPath::FullAd),
        ),
        (
            "FD Jacobian, coloured columns",
            Tangent::ColouredFiniteDifference,
        ),
    ];
    if fd {
        cases.push(("FD Jacobian, column by column", Tangent::FiniteDifference));
    }
    cases
        .into_iter()
        .map(|(label, tangent)| {
            let r = if matches!(tangent, Tangent::Elements(_)) {
                repeats
            } else {
                1
            };
            best_timed(&scene, tangent, r).map(|timing| PathRow { label, timing })
        })
        .collect()
}

/// One row of the Newton-tolerance table.
#[derive(Clone, Debug)]
pub struct ToleranceRow {
    /// `residual_tol = step_tol`.
    pub tol: f64,
    /// Best wall time (s).
    pub seconds: f64,
    /// Newton iterations over the run.
    pub iterations: usize,
    /// Final reaction.
    pub reaction: f64,
}

/// S5 at Newton tolerances `tols` (the last is the reference).
pub fn tolerances(steps: usize, tols: &[f64], repeats: usize) -> Vec<Result<ToleranceRow, String>> {
    tols.iter()
        .map(|&tol| {
            let mut scene = s5(steps);
            scene.newton.tolerances.residual = Some(tol);
            scene.newton.tolerances.step = Some(tol);
            let (seconds, run) =
                best_run(&scene, repeats).map_err(|e| format!("tol {tol:.0e}: {e}"))?;
            Ok(ToleranceRow {
                tol,
                seconds,
                iterations: run.steps.iter().map(|s| s.iterations).sum(),
                reaction: run.steps.last().map_or(f64::NAN, |s| s.reaction),
            })
        })
        .collect()
}

/// One row of the S7 Newton-tolerance table.
#[derive(Clone, Debug)]
pub struct WoundToleranceRow {
    /// `residual_tol = step_tol` (the residual against S7's force scale).
    pub tol: f64,
    /// Best wall time of the whole run (s).
    pub seconds: f64,
    /// Newton iterations over the run.
    pub iterations: usize,
    /// `r_A` at every step after ablation.
    pub ratios: Vec<f64>,
}

impl WoundToleranceRow {
    /// The recoil: the largest `r_A`.
    pub fn max_ratio(&self) -> f64 {
        self.ratios.iter().copied().fold(f64::NAN, f64::max)
    }

    /// `r_A` at the last step.
    pub fn final_ratio(&self) -> f64 {
        self.ratios.last().copied().unwrap_or(f64::NAN)
    }

    /// The largest `|r_A − r_A,ref|` over the steps after ablation; NaN when
    /// the two runs do not have the same steps.
    pub fn max_deviation(&self, reference: &Self) -> f64 {
        if self.ratios.len() != reference.ratios.len() {
            return f64::NAN;
        }
        self.ratios
            .iter()
            .zip(&reference.ratios)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }
}

/// S7 on the fixed topology (`s7-fixed`: 81 cells, 5 ablated, the whole
/// protocol) at Newton tolerances `tols` (the last is the reference).
pub fn wound_tolerances(tols: &[f64], repeats: usize) -> Vec<Result<WoundToleranceRow, String>> {
    tols.iter()
        .map(|&tol| {
            let mut scene = WoundHealing::s7(10, 5, None);
            scene.newton.tolerances.residual = Some(tol);
            scene.newton.tolerances.step = Some(tol);
            let (seconds, run) = best_of(repeats, || {
                run_wound(&scene, &mut |_, _, _, _| {}).map_err(|e| e.to_string())
            });
            let run = run.map_err(|e| format!("tol {tol:.0e}: {e}"))?;
            Ok(WoundToleranceRow {
                tol,
                seconds,
                iterations: run.steps.iter().map(|s| s.iterations).sum(),
                ratios: run
                    .steps
                    .iter()
                    .filter(|s| s.wound_ratio.is_finite())
                    .map(|s| s.wound_ratio)
                    .collect(),
            })
        })
        .collect()
}

/// One row of the ξ-relaxation table.
#[derive(Clone, Debug)]
pub struct XiRow {
    /// `λ_ξ` (`None`: every vertex at its barycentre).
    pub lambda: Option<f64>,
    /// Best wall time (s).
    pub seconds: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// `E_V` over all vertices.
    pub e_vertex: f64,
    /// `E_V` over the tissue-boundary vertices (where S6 relaxes).
    pub e_vertex_boundary: f64,
    /// Reaction.
    pub reaction: f64,
    /// Unknowns.
    pub dofs: usize,
}

/// S6 (`k_V = k_vertex`) at each `λ_ξ`.
pub fn xi_relaxation(
    k_vertex: f64,
    lambdas: &[Option<f64>],
    repeats: usize,
) -> Vec<Result<XiRow, String>> {
    lambdas
        .iter()
        .map(|&lambda| {
            let scene = Stretch::s6(k_vertex, lambda);
            let (seconds, run) = best_run(&scene, repeats)?;
            let last = run.steps.last().ok_or("no step")?;
            Ok(XiRow {
                lambda,
                seconds,
                iterations: run.steps.iter().map(|s| s.iterations).sum(),
                e_vertex: last.e_vertex,
                e_vertex_boundary: last.e_vertex_boundary,
                reaction: last.reaction,
                dofs: run.tissue.dofs.len(),
            })
        })
        .collect()
}

/// Newton's iteration limit on remodelled runs: a map that breaks
/// equilibrium (the source's) needs more than the default 50 at some steps.
pub const REMODEL_MAX_ITERATIONS: usize = 200;

/// One row of the EPM table.
#[derive(Clone, Debug)]
pub struct EpmRow {
    /// The map (`None`: no map, rest lengths by the policy only).
    pub map: Option<(MapNetworks, MapVariant)>,
    /// Remodelling (re-triangulation, transfer, map, rebuild) of the best
    /// run (s).
    pub remodel_seconds: f64,
    /// Steps whose topology changed (a map ran).
    pub remodel_steps: usize,
    /// Mean post-map equilibrium error `‖g − r‖/max(‖r‖, 1)`.
    pub mean_error_after: f64,
    /// Largest post-map error.
    pub max_error_after: f64,
    /// Mean error before mapping (on the new topology).
    pub mean_error_before: f64,
    /// Steps where the map could not match exactly.
    pub infeasible_steps: usize,
    /// Newton iterations over the run.
    pub iterations: usize,
    /// Final reaction.
    pub reaction: f64,
    /// Final total energy.
    pub energy: f64,
}

/// S5 (`k_D`, `k_V`, no areas) on a Delaunay-updated topology, with each
/// map.
pub fn epm(
    k_nodal: f64,
    k_vertex: f64,
    steps: usize,
    repeats: usize,
) -> Vec<Result<EpmRow, String>> {
    let maps = [
        None,
        Some((MapNetworks::Full, MapVariant::Source)),
        Some((MapNetworks::Full, MapVariant::Consistent)),
        Some((MapNetworks::Split, MapVariant::Source)),
        Some((MapNetworks::Split, MapVariant::Consistent)),
    ];
    maps.into_iter()
        .map(|map| {
            let mut scene = Stretch::s5(k_nodal, k_vertex, 0.0);
            scene.steps = steps;
            scene.newton.max_iterations = REMODEL_MAX_ITERATIONS;
            scene.remodel = Some(Remodel {
                policy: RestPolicy::Refresh,
                map,
                scope: Default::default(),
            });
            let (_, run) = best_run(&scene, repeats)?;
            let reports: Vec<_> = run.steps.iter().filter_map(|s| s.map.as_ref()).collect();
            let remodel_steps = run
                .steps
                .iter()
                .filter(|s| s.nodal_events + s.vertex_events > 0)
                .count();
            let n = reports.len().max(1) as f64;
            let last = run.steps.last().ok_or("no step")?;
            Ok(EpmRow {
                map,
                remodel_seconds: run.remodel_seconds,
                remodel_steps,
                mean_error_after: reports.iter().map(|r| r.error_after).sum::<f64>() / n,
                max_error_after: reports.iter().map(|r| r.error_after).fold(0.0, f64::max),
                mean_error_before: reports.iter().map(|r| r.error_before).sum::<f64>() / n,
                infeasible_steps: reports.iter().filter(|r| !r.feasible).count(),
                iterations: run.steps.iter().map(|s| s.iterations).sum(),
                reaction: last.reaction,
                energy: last.energies.total(),
            })
        })
        .collect()
}

/// The source's table 4.2 (MATLAB seconds, S5 on 81 cells): networks ×
/// (remodelling, λ_A) → seconds.
pub const SOURCE_TABLE_4_2: [(&str, [f64; 4]); 3] = [
    ("nodal only", [59.0, 321.0, 44.0, 257.0]),
    ("vertex only", [153.0, 376.0, 108.0, 376.0]),
    ("nodal + vertex", [183.0, 397.0, 125.0, 343.0]),
];

/// `k_D` of table 4.2's vertex-only cells (with `k_V = 1`): the nodal
/// network inhibited as the source inhibits one, its stiffness scaled by
/// 10⁻⁶ (MODEL.md §12b.8; Fig. 4.15b), not removed.
pub const VERTEX_ONLY_NODAL_STIFFNESS: f64 = 1e-6;

/// One cell of the table-4.2 replica.
#[derive(Clone, Debug)]
pub struct Table42Cell {
    /// Networks.
    pub networks: &'static str,
    /// Remodelling on.
    pub remodel: bool,
    /// Area penalty on.
    pub areas: bool,
    /// Our best wall time (s).
    pub seconds: f64,
    /// The source's MATLAB time (s).
    pub source: f64,
    /// Newton iterations of our run.
    pub iterations: usize,
    /// Of our time, remodelling (re-triangulation, transfer, map, rebuild).
    pub remodel_seconds: f64,
    /// Most Newton iterations of one step.
    pub max_step_iterations: usize,
    /// Nodal bars born + died over the run (0 on a fixed topology).
    pub nodal_events: usize,
    /// Total energy at the end.
    pub final_energy: f64,
}

/// The 12 combinations of table 4.2 on S5 (81 cells, 60 steps).
pub fn table_4_2(repeats: usize) -> Vec<Result<Table42Cell, String>> {
    let mut out = Vec::new();
    for (networks, source) in SOURCE_TABLE_4_2 {
        let (kd, kv) = match networks {
            "nodal only" => (1.0, 0.0),
            // MODEL.md §12b.8: the source inhibits a network by scaling
            // its stiffness by 10⁻⁶ (Fig. 4.15b), not by removing it
            "vertex only" => (VERTEX_ONLY_NODAL_STIFFNESS, 1.0),
            _ => (1.0, 0.1),
        };
        for (k, (remodel, areas)) in [(true, false), (true, true), (false, false), (false, true)]
            .into_iter()
            .enumerate()
        {
            let lambda = if areas { 5.0 * f64::max(kd, kv) } else { 0.0 };
            let mut scene = Stretch::s5(kd, kv, lambda);
            if remodel {
                scene.newton.max_iterations = REMODEL_MAX_ITERATIONS;
                scene.remodel = Some(Remodel {
                    policy: RestPolicy::Refresh,
                    map: Some((MapNetworks::Full, MapVariant::Consistent)),
                    scope: Default::default(),
                });
                // cells keep their pressure across a neighbour change (with
                // their reference area kept, the jump of the ring's area
                // crumples the tissue: the extra row below)
                scene.spec.area_transfer = AreaTransfer::KeepPressure;
            }
            out.push(table_cell(&scene, repeats, networks, source[k]));
            if networks == "nodal + vertex" && remodel && areas {
                scene.spec.area_transfer = AreaTransfer::KeepReference;
                out.push(table_cell(&scene, repeats, KEPT_REFERENCE, source[k]));
            }
        }
    }
    out
}

/// The extra row of table 4.2: remodelled with areas, cells keeping their
/// reference area (spec §8) rather than their pressure.
pub const KEPT_REFERENCE: &str = "nodal + vertex, A_m0 kept";

fn table_cell(
    scene: &Stretch,
    repeats: usize,
    networks: &'static str,
    source: f64,
) -> Result<Table42Cell, String> {
    let label = |e: String| {
        format!(
            "{networks} / {} / λ_A {}: {e}",
            if scene.remodel.is_some() {
                "remodelled"
            } else {
                "fixed"
            },
            if scene.spec.area_penalty > 0.0 {
                "> 0"
            } else {
                "= 0"
            }
        )
    };
    best_run(scene, repeats)
        .map_err(label)
        .map(|(seconds, run)| Table42Cell {
            networks,
            remodel: scene.remodel.is_some(),
            areas: scene.spec.area_penalty > 0.0,
            seconds,
            source,
            iterations: run.steps.iter().map(|s| s.iterations).sum(),
            remodel_seconds: run.remodel_seconds,
            max_step_iterations: run.steps.iter().map(|s| s.iterations).max().unwrap_or(0),
            nodal_events: run.steps.iter().map(|s| s.nodal_events).sum(),
            final_energy: run.steps.last().map_or(0.0, |s| s.energies.total()),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    fn row(tol: f64, ratios: Vec<f64>) -> WoundToleranceRow {
        WoundToleranceRow {
            tol,
            seconds: 1.0,
            iterations: 1,
            ratios,
        }
    }

    #[test]
    fn wound_tolerance_measures() {
        let reference = row(1e-12, vec![1.0, 1.4, 0.5]);
        let r = row(1e-4, vec![1.0, 1.5, 0.25]);
        assert_eq!(r.max_ratio(), 1.5);
        assert_eq!(r.final_ratio(), 0.25);
        assert_abs_diff_eq!(r.max_deviation(&reference), 0.25, epsilon = 1e-15);
        assert!(row(1e-4, vec![1.0]).max_deviation(&reference).is_nan());
        assert!(row(1e-4, vec![]).final_ratio().is_nan());
    }
}
