//! Remodelling: the Equilibrium-Preserving Map is an exact no-op on an
//! unchanged topology (the source's variant is not), matches the nodal
//! forces after real neighbour changes whenever that is feasible, and keeps
//! the stretch reaction near the fixed-topology curve.

mod common;
use common::r_squared;

mod support;
use support::max_abs_diff;

use approx::assert_abs_diff_eq;
use monolayer::model::Model;
use monolayer::pipeline::Remodel;
use monolayer::remodel::{
    Criterion, MapNetworks, MapTargets, MapVariant, Prior, Regularisation, RestPolicy,
    map_rest_lengths,
};
use monolayer::scenes::stretch::{Stretch, StretchRun, run_stretch};
use monolayer::system::System;
use monolayer::tissue::TissueSets;

fn rests(sets: &TissueSets, model: &Model) -> Vec<f64> {
    let mut r: Vec<f64> = Vec::new();
    for &h in &sets.nodal {
        r.extend(
            model[h]
                .elements()
                .iter()
                .filter_map(|e| e.law.committed_rest()),
        );
    }
    for &h in &sets.vertex {
        r.extend(
            model[h]
                .elements()
                .iter()
                .filter_map(|e| e.law.committed_rest()),
        );
    }
    r
}

fn stretched(areas: f64) -> StretchRun {
    let mut s = Stretch::s5(1.0, 0.1, areas);
    s.steps = 10;
    s.stretch = 0.05;
    run_stretch(&s).unwrap()
}

#[test]
fn epm_is_an_exact_no_op_on_an_unchanged_topology() {
    let run = stretched(5.0);
    let u = run.state.clone();
    let sets = run.tissue.sets.clone();
    let targets = MapTargets::record(&run.tissue, run.system.model(), &u);
    let before = rests(&sets, run.system.model());
    let reaction = run.system.residual(&u);
    let mut system = run.system;
    let regularised = [
        Regularisation::WOUND,
        Regularisation {
            prior: Prior::RestLengths,
            criterion: Criterion::LCurve,
        },
    ]
    .map(MapVariant::Regularised);
    let variants = [MapVariant::Consistent].into_iter().chain(regularised);
    for (networks, variant) in
        variants.flat_map(|v| [MapNetworks::Full, MapNetworks::Split].map(|n| (n, v)))
    {
        let (mut model, constraints) = system.into_parts();
        let report = map_rest_lengths(&sets, &mut model, &u, &targets, networks, variant).unwrap();
        let after = rests(&sets, &model);
        let change = before
            .iter()
            .zip(&after)
            .map(|(a, b)| (b / a - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(
            change < 1e-10,
            "{networks:?} {variant:?}: rest lengths moved by {change}"
        );
        assert!(report.feasible && report.error_after < 1e-12, "{report:?}");
        assert_eq!(report.weight.is_some(), variant != MapVariant::Consistent);
        system = System::new(model, constraints).unwrap();
        let r = system.residual(&u);
        let d = max_abs_diff(&r, &reaction);
        assert!(
            d < 1e-12,
            "{networks:?} {variant:?}: reactions changed by {d}"
        );
    }
    // the source's variant is not a no-op (spec §12.2): measure it
    let (mut model, _) = system.into_parts();
    let report = map_rest_lengths(
        &sets,
        &mut model,
        &u,
        &targets,
        MapNetworks::Full,
        MapVariant::Source,
    )
    .unwrap();
    eprintln!(
        "source EPM on an unchanged topology: rest lengths change by up to {:.2} %, equilibrium error {:.2e}",
        100.0 * report.max_relative_change,
        report.error_after
    );
    assert!(
        report.max_relative_change > 1e-3 && report.error_after > 1e-3,
        "{report:?}"
    );
}

/// S5 without areas, `k_D = 10 k_V`, Delaunay-updated after every step.
#[test]
fn s5_variable_topology_epm_keeps_equilibrium_and_the_reaction() {
    let base = Stretch::s5(1.0, 0.1, 0.0);
    let fixed = run_stretch(&base).unwrap();
    let mut worst_refresh: f64 = 0.0;
    for networks in [
        MapNetworks::Full,
        MapNetworks::Split,
        MapNetworks::SplitBalanced,
    ] {
        let mut scene = base.clone();
        scene.remodel = Some(Remodel {
            policy: RestPolicy::Refresh,
            map: Some((networks, MapVariant::Consistent)),
            scope: Default::default(),
        });
        let run = run_stretch(&scene).unwrap();
        let events: usize = run
            .steps
            .iter()
            .map(|s| s.nodal_events + s.vertex_events)
            .sum();
        assert!(events > 0, "the scene must remodel");
        let maps: Vec<_> = run.steps.iter().filter_map(|s| s.map.as_ref()).collect();
        assert!(!maps.is_empty());
        for m in &maps {
            worst_refresh = worst_refresh.max(m.error_before);
            if m.feasible {
                assert!(m.error_after <= 1e-8, "{networks:?}: {m:?}");
                if networks != MapNetworks::Full {
                    assert!(
                        m.nodal_error_after.unwrap() <= 1e-8
                            && m.vertex_error_after.unwrap() <= 1e-8
                            && m.transferred <= 1e-8
                            && !m.corrected,
                        "{m:?}"
                    );
                }
            } else if networks == MapNetworks::SplitBalanced && m.infeasible_bars == 0 {
                // the vertex network could not match alone: its remainder
                // went to the nodal network, and the total still matches
                assert!(m.transferred > 1e-8 && m.error_after <= 1e-8, "{m:?}");
            }
        }
        let feasible = maps.iter().filter(|m| m.feasible).count();
        assert!(
            feasible * 2 > maps.len(),
            "{networks:?}: only {feasible} of {} maps feasible",
            maps.len()
        );
        let deviation = run
            .steps
            .iter()
            .zip(&fixed.steps)
            .map(|(a, b)| (a.reaction / b.reaction - 1.0).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{networks:?} EPM: {events} events, worst reaction deviation {:.2} %",
            100.0 * deviation
        );
        assert!(
            deviation < 0.05,
            "{networks:?}: reaction deviates by {deviation}"
        );
    }
    eprintln!("refresh policy's worst equilibrium error after a remodelling: {worst_refresh:.2e}");
    assert!(
        worst_refresh > 1e-3,
        "the refresh policy alone does not preserve equilibrium"
    );
}

/// With the vertex network stiffer (`k_D = 0.1 k_V`) the full map keeps the
/// reaction within 5 % while refreshing alone lets the tissue flow.
#[test]
fn s5_stiff_vertex_network_full_epm_vs_refresh() {
    let base = Stretch::s5(0.1, 1.0, 0.0);
    let fixed = run_stretch(&base).unwrap();
    let deviation = |map| {
        let mut scene = base.clone();
        scene.remodel = Some(Remodel {
            policy: RestPolicy::Refresh,
            map,
            scope: Default::default(),
        });
        let run = run_stretch(&scene).unwrap();
        run.steps
            .iter()
            .zip(&fixed.steps)
            .map(|(a, b)| (a.reaction / b.reaction - 1.0).abs())
            .fold(0.0, f64::max)
    };
    let full = deviation(Some((MapNetworks::Full, MapVariant::Consistent)));
    let split = deviation(Some((MapNetworks::Split, MapVariant::Consistent)));
    let balanced = deviation(Some((MapNetworks::SplitBalanced, MapVariant::Consistent)));
    let refresh = deviation(None);
    eprintln!(
        "k_D = 0.1 k_V: worst deviation full {full:.3}, split {split:.3}, balanced split \
         {balanced:.3}, refresh only {refresh:.3}"
    );
    assert!(full < 0.05, "full EPM deviates by {full}");
    // the plain split leaves unmatched what the new vertex bars cannot
    // carry (≈ 7 %); the balanced split hands it to the nodal network, then
    // corrects what the soft nodal network had to clamp (5.2 % without the
    // correction)
    assert!(balanced < 0.05, "balanced split EPM deviates by {balanced}");
    assert!(split > balanced, "split {split} vs balanced {balanced}");
    assert!(refresh > 3.0 * full, "refresh {refresh} vs full {full}");
}

/// S1: the frozen network responds linearly; re-triangulating makes the
/// response depart from it, the slope jumping where neighbours change.
#[test]
fn s1_frozen_is_linear_and_neighbour_changes_make_the_slope_jump() {
    use monolayer::scenes::extension::{Extension, run_extension};
    let frozen = run_extension(&Extension::s1(false)).unwrap();
    let dynamic = run_extension(&Extension::s1(true)).unwrap();
    let curve = |s: &[monolayer::scenes::extension::ExtensionStep]| {
        s.iter()
            .map(|s| (s.force, s.displacement))
            .collect::<Vec<_>>()
    };
    let r2 = r_squared(&curve(&frozen));
    assert!(r2 > 0.999, "frozen R² = {r2}");
    assert!(frozen.iter().all(|s| s.events == 0));
    let events: Vec<usize> = dynamic
        .iter()
        .filter(|s| s.events > 0)
        .map(|s| s.step)
        .collect();
    assert!(!events.is_empty(), "the dynamic topology must change");
    // the increments of the dynamic curve: where they jump most, neighbours changed
    let d: Vec<f64> = dynamic
        .windows(2)
        .map(|w| w[1].displacement - w[0].displacement)
        .collect();
    let (k, _) = d
        .windows(2)
        .enumerate()
        .map(|(k, w)| (k, (w[1] - w[0]).abs()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    // d[k] is the increment into step k + 2, d[k + 1] into step k + 3; the
    // topology changed after step k + 1 or k + 2, or inside step k + 3
    // (events inside a step are recorded in it)
    let step = k + 2;
    assert!(
        events
            .iter()
            .any(|&e| e + 1 == step || e == step || e == step + 1),
        "largest slope jump at step {step}, events at {events:?}"
    );
    let (f_end, d_end) = (
        frozen.last().unwrap().displacement,
        dynamic.last().unwrap().displacement,
    );
    eprintln!(
        "S1: frozen R² {r2:.6}; events at {events:?}; final displacement frozen {f_end:.4}, dynamic {d_end:.4}"
    );
    assert!(d_end > f_end, "remodelling must soften the response");
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let sab: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let saa: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let sbb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    sab / (saa * sbb).sqrt()
}

fn max_reaction(run: &StretchRun) -> f64 {
    run.steps
        .iter()
        .map(|s| s.reaction)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// S3 with M1 (elastic, k = 0.8): the frozen network's reaction grows
/// linearly to u_x = 20; re-triangulating after every step (with or
/// without relaxation) caps it, the series carries the neighbour changes
/// per step, and the reaction drops exactly where neighbours changed.
#[test]
fn s3_elastic_remodelling_caps_the_reaction_and_its_drops_follow_neighbour_changes() {
    use monolayer::scenes::pull::{S3_PULL, S3Material};
    let frozen = run_stretch(&Stretch::s3(S3Material::Elastic, None)).unwrap();
    assert!(frozen.steps.iter().all(|s| s.nodal_events == 0));
    let frozen_max = max_reaction(&frozen);
    assert_abs_diff_eq!(frozen.steps.last().unwrap().u_x, S3_PULL, epsilon = 1e-12);
    for policy in [RestPolicy::Refresh, RestPolicy::Keep] {
        let run = run_stretch(&Stretch::s3(S3Material::Elastic, Some(policy))).unwrap();
        let events: Vec<f64> = run.steps.iter().map(|s| s.nodal_events as f64).collect();
        let total: f64 = events.iter().sum();
        let remodelled = events.iter().filter(|&&e| e > 0.0).count();
        assert!(run.steps.iter().all(|s| s.vertex_events == 0));
        let max = max_reaction(&run);
        // ΔR of step n, against the events of the remodelling after step
        // n − 1 (the topology step n starts on) and inside step n (recorded
        // in it)
        let d: Vec<f64> = run
            .steps
            .windows(2)
            .map(|w| w[1].reaction - w[0].reaction)
            .collect();
        let before: Vec<f64> = events.windows(2).map(|w| w[0] + w[1]).collect();
        let r = pearson(&d, &before);
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let mut by_jump: Vec<usize> = (0..d.len()).collect();
        by_jump.sort_by(|&a, &b| (d[b] - mean).abs().total_cmp(&(d[a] - mean).abs()));
        let drops_without_events = (0..d.len())
            .filter(|&k| d[k] < 0.0 && before[k] == 0.0)
            .count();
        eprintln!(
            "S3 M1 {policy:?}: max reaction {max:.3} (frozen {frozen_max:.3}), {total} events \
             over {remodelled} of {} steps, corr(ΔR, events) {r:.3}, largest jumps at steps {:?}",
            run.steps.len(),
            by_jump[..5].iter().map(|&k| k + 2).collect::<Vec<_>>()
        );
        assert!(
            total >= 100.0 && remodelled >= 30,
            "{policy:?}: {total} events in {remodelled} steps"
        );
        // the source reports ≈ 2.5 (with its own, unstated, perturbation and
        // grips); ours saturates near 5, a quarter of the frozen network's
        assert!((4.0..6.5).contains(&max), "{policy:?}: max reaction {max}");
        assert!(max < 0.35 * frozen_max, "{policy:?}: {max} vs {frozen_max}");
        if policy == RestPolicy::Refresh {
            assert!(r < -0.5, "corr(ΔR, events) = {r}");
            for &k in &by_jump[..5] {
                assert!(
                    before[k] > 0.0,
                    "jump {:.3} at step {} without a neighbour change before it",
                    d[k],
                    k + 2
                );
            }
            assert_eq!(
                drops_without_events, 0,
                "the reaction drops only after remodelling"
            );
        }
    }
}

/// S3 with M2 (active, γ = 0.01, ε_c = 0), remodelled with relaxation:
/// held at u_x = 20 the reaction relaxes towards zero, like a Maxwell fluid.
#[test]
fn s3_active_held_tissue_relaxes_towards_zero_reaction() {
    use monolayer::scenes::pull::S3Material;
    let scene = Stretch::s3(S3Material::Active, Some(RestPolicy::Refresh));
    assert!(scene.hold_steps > 0);
    let run = run_stretch(&scene).unwrap();
    let pulled = run.steps[scene.steps - 1].reaction;
    let held = run.steps.last().unwrap().reaction;
    let events: usize = run.steps.iter().map(|s| s.nodal_events).sum();
    let ratio = held / pulled;
    eprintln!(
        "S3 M2 refresh: reaction {pulled:.4} at the end of the pull, {held:.4} after {} held \
         steps ({:.2} %), max {:.3}, {events} events",
        scene.hold_steps,
        100.0 * ratio,
        max_reaction(&run)
    );
    assert!(events > 0);
    assert!(pulled > 0.5, "{pulled}");
    assert!(
        (0.0..0.05).contains(&ratio),
        "relaxed to {ratio} of the pull"
    );
    // the active bars also relax while pulling: M2 stays below M1
    let elastic =
        run_stretch(&Stretch::s3(S3Material::Elastic, Some(RestPolicy::Refresh))).unwrap();
    assert!(max_reaction(&run) < 0.9 * max_reaction(&elastic));
}

#[test]
fn s3_scene_file_equals_the_built_in_scene() {
    use monolayer::scenes::pull::S3Material;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/s3.toml");
    let file = monolayer::scene_file::load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        file,
        Stretch::s3(S3Material::Elastic, Some(RestPolicy::Refresh))
    );
    assert_eq!(monolayer::run::scene("s3"), Some(file));
}

/// The vertex network with areas (and a nodal branch of stiffness 0),
/// remodelled, as a scene file writes table 4.2's failing cell — the first
/// 20 of its 60 steps: neighbour changes give boundary nodes cells of their
/// own. A cell born so is at rest, its reference area recorded as its area
/// when born (the area its element takes), so every step's area change is
/// a number (it was NaN from step 18, and the run's CSV refused it: a born
/// cell's reference area was left undefined).
#[test]
fn cells_born_by_remodelling_have_a_reference_area() {
    use monolayer::scene_file::Override;
    use monolayer::scenes::Scene;
    let sets: Vec<Override> = [
        "tissue.nodal[0].k=0.0",
        "tissue.vertex[0].k=1.0",
        "tissue.area_penalty=5.0",
        "tissue.area_transfer=keep-pressure",
        // the source's update once per step: with the events inside the
        // step, this tissue folds at step 8 and is refused (MODEL.md §12b.10)
        "tissue.remodel_events=\"per-step\"",
        "newton.max_iterations=200",
        "loading.steps=20",
        "loading.stretch=0.1",
    ]
    .iter()
    .map(|s| Override::parse(s).unwrap())
    .collect();
    let Scene::Stretch(scene) = monolayer::run::builtin_with("s5-remodel", &sets).unwrap() else {
        panic!("not a stretch scene")
    };
    let run = run_stretch(&scene).unwrap();
    for c in run.tissue.topology.cells() {
        let a0 = run.tissue.area0[c.node as usize];
        assert!(a0.is_finite() && a0 > 0.0, "cell {}: A0 = {a0}", c.node);
    }
    for s in &run.steps {
        assert!(
            s.mean_area_change.is_finite() && s.max_area_change.is_finite(),
            "step {}: {} {}",
            s.step,
            s.mean_area_change,
            s.max_area_change
        );
    }
}
