//! Wound healing (S7, spec §10): recoil after ablation, closure by the
//! contractile ring, and what each network's stiffness does to it.

use approx::abs_diff_eq;
use monolayer::scenes::wound::{WoundHealing, WoundRun, WoundStep, run_wound};

fn run(scene: &WoundHealing) -> WoundRun {
    run_wound(scene, &mut |_, _, _, _| {}).unwrap_or_else(|e| panic!("S7: {e}"))
}

fn phase(run: &WoundRun, p: u8) -> Vec<&WoundStep> {
    run.steps.iter().filter(|s| s.phase == p).collect()
}

fn final_ratio(run: &WoundRun) -> f64 {
    run.steps.last().map_or(f64::NAN, |s| s.wound_ratio)
}

/// Recoil above 100 % while the ring is at its intact contractility, then
/// closure below 50 % once it rises; every recorded number finite.
fn assert_recoil_then_closure(run: &WoundRun, label: &str) -> (f64, f64) {
    let wounded = phase(run, 1);
    let healing = phase(run, 2);
    assert!(!wounded.is_empty() && !healing.is_empty(), "{label}");
    let recoil = wounded.iter().map(|s| s.wound_ratio).fold(0.0, f64::max);
    let closed = final_ratio(run);
    eprintln!(
        "{label}: r_A peaks at {recoil:.4} before the ring contracts, ends at {closed:.4}; \
         {} steps, {:.2} s",
        run.steps.len(),
        run.seconds
    );
    assert!(recoil > 1.05, "{label}: no recoil (peak r_A {recoil})");
    // the recoil is the wound opening: r_A grows through the wounded phase
    assert!(wounded.last().unwrap().wound_ratio > wounded[0].wound_ratio);
    assert!(
        closed < 0.5,
        "{label}: the wound did not close (r_A {closed})"
    );
    // closure: r_A falls through the healing phase
    let first = healing[0].wound_ratio;
    assert!(closed < first, "{label}: r_A {first} → {closed}");
    for s in &run.steps {
        assert!(
            s.energies.total().is_finite() && s.ring_tension.is_finite(),
            "{label}: step {}",
            s.step
        );
    }
    (recoil, closed)
}

/// The mean wound-ring tension in phase `p`.
fn mean_ring_tension(run: &WoundRun, p: u8) -> f64 {
    let steps = phase(run, p);
    steps.iter().map(|s| s.ring_tension).sum::<f64>() / steps.len() as f64
}

#[test]
fn s7_recoils_then_closes() {
    let run = run(&WoundHealing::s7(10, 5, None));
    assert_eq!(run.ablated.len(), 5);
    assert_eq!(run.steps.len(), 102);
    let (recoil, closed) = assert_recoil_then_closure(&run, "S7 10×10");
    // the ring carries tension, and more once its contractility rises
    let (wounded, healing) = (mean_ring_tension(&run, 1), mean_ring_tension(&run, 2));
    assert!(
        wounded > 0.0 && healing > 2.0 * wounded,
        "{wounded} → {healing}"
    );
    // the figures of this scene (Δt = 0.05, seed 1): 1.418 and 0.0022
    assert!((1.2..1.7).contains(&recoil), "{recoil}");
    assert!(closed < 0.05, "{closed}");
}

#[test]
fn s7_on_a_20_by_20_grid_with_7_ablated_cells() {
    let run = run(&WoundHealing::s7(20, 7, None));
    assert_eq!(run.ablated.len(), 7);
    assert_recoil_then_closure(&run, "S7 20×20");
}

/// Removing vertex stiffness (×1e-6) leaves the wound open — the ring is a
/// vertex-bar structure; removing nodal stiffness barely matters.
#[test]
fn s7_vertex_stiffness_closes_the_wound_nodal_barely_matters() {
    let reference = final_ratio(&run(&WoundHealing::s7(10, 5, None)));
    let no_vertex = final_ratio(&run(
        &WoundHealing::s7(10, 5, None).with_stiffness_factors(1.0, 1e-6)
    ));
    let no_nodal = final_ratio(&run(
        &WoundHealing::s7(10, 5, None).with_stiffness_factors(1e-6, 1.0)
    ));
    eprintln!(
        "final r_A: reference {reference:.4}, no vertex {no_vertex:.4}, no nodal {no_nodal:.4}"
    );
    assert!(no_vertex > reference + 0.5, "{no_vertex} vs {reference}");
    assert!(
        abs_diff_eq!(
            no_nodal,
            reference,
            epsilon = 0.1 * (no_vertex - reference).abs()
        ),
        "{no_nodal} vs {reference} vs {no_vertex}"
    );
}

/// S7 on a remodelled topology (flip hysteresis 1 rad, cells keep their
/// pressure across ring changes) with the full and the split map as the
/// built-in scenes map (regularised by the discrepancy principle, τ = 1.1),
/// over five seeds: the protocol runs through, neighbours change, the
/// wound recoils and closes. The source's claim — the split map keeps the
/// wound-ring tension, the full map smears it — holds only on average and
/// not robustly (docs/STABILITY.md, "The map's regularisation": over the
/// settings swept, per-seed ratios 0.64–2.8, means 0.92–2.2): what holds
/// with these settings, and is asserted, is that the two maps' healing
/// ring tensions agree to within about a third, split slightly above on
/// average (measured 1.099, 1.203, 0.655, 1.259, 0.925; mean 1.028; with
/// new wound-edge vertices at the barycentre instead of on the previous
/// outline 0.974, 1.124, 0.862, 1.215, 1.165; mean 1.068). Measured with
/// the source's remodelling once per step: with the events inside the step
/// (the default) seed 1's ratio is 1.95 and seed 3's split run fails at
/// step 71 (Newton, 100 iterations; docs/STABILITY.md).
#[test]
fn s7_remodelled_with_full_and_split_maps() {
    use monolayer::pipeline::Remodel;
    use monolayer::remodel::{MapNetworks, MapVariant, Regularisation, RestPolicy};
    let mut ratios = Vec::new();
    for seed in 1..=5 {
        let mut ring = Vec::new();
        for networks in [MapNetworks::Full, MapNetworks::Split] {
            let remodel = Remodel {
                policy: RestPolicy::Refresh,
                map: Some((networks, MapVariant::Regularised(Regularisation::WOUND))),
                scope: Default::default(),
            };
            let mut scene = WoundHealing::s7(10, 5, Some(remodel));
            scene.seed = seed;
            scene.spec.remodel_events = monolayer::tissue::RemodelEvents::PerStep;
            let run = run(&scene);
            let label = format!("S7 {networks:?} map, seed {seed}");
            assert_recoil_then_closure(&run, &label);
            let events: usize = run.steps.iter().map(|s| s.events).sum();
            let maps: Vec<_> = run.steps.iter().filter_map(|s| s.map.as_ref()).collect();
            assert!(events > 0 && !maps.is_empty(), "{label}: no remodelling");
            for m in &maps {
                assert!(m.error_before.is_finite() && m.error_after.is_finite());
                // the criterion chose a weight in its search range, and the
                // map never made the equilibrium error worse
                let a = m.weight.expect("a regularised map reports its weight");
                assert!((1e-10..=1e2).contains(&a), "{label}: weight {a}");
                assert!(m.error_after <= m.error_before.max(1e-9), "{label}: {m:?}");
            }
            let mean = run.healing_ring_tension().unwrap();
            assert!((mean - mean_ring_tension(&run, 2)).abs() < 1e-12);
            eprintln!(
                "{label}: {events} events in {} remodelling steps, mean map error {:.3} → {:.3}, \
                 mean ring tension while healing {mean:.3}",
                maps.len(),
                maps.iter().map(|m| m.error_before).sum::<f64>() / maps.len() as f64,
                maps.iter().map(|m| m.error_after).sum::<f64>() / maps.len() as f64,
            );
            ring.push(mean);
        }
        ratios.push(ring[1] / ring[0]);
    }
    eprintln!("ring tension split / full per seed: {ratios:.3?}");
    for r in &ratios {
        assert!((0.6..1.35).contains(r), "split / full ring tension {r}");
    }
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    assert!((1.0..1.15).contains(&mean), "mean split / full {mean}");
}

/// Impossible wound parameters are errors naming them, before any step.
#[test]
fn bad_wound_parameters_are_errors() {
    let base = WoundHealing::s7(10, 5, None);
    let cases: Vec<(&str, WoundHealing)> = vec![
        (
            "wound.ring_factor",
            WoundHealing {
                ring_factor: f64::NAN,
                ..base.clone()
            },
        ),
        (
            "wound.interior_stiffness",
            WoundHealing {
                interior_stiffness: -0.1,
                ..base.clone()
            },
        ),
        (
            "wound.clamped_rows",
            WoundHealing {
                clamped_rows: 4,
                ..base.clone()
            },
        ),
        (
            "wound.ablated_cells",
            WoundHealing {
                ablated_cells: 0,
                ..base.clone()
            },
        ),
        (
            "wound.ablated_cells",
            WoundHealing {
                ablated_cells: 81,
                ..base.clone()
            },
        ),
        (
            "grid",
            WoundHealing {
                grid: 1,
                ..base.clone()
            },
        ),
        (
            "amplitude",
            WoundHealing {
                amplitude: f64::INFINITY,
                ..base.clone()
            },
        ),
    ];
    for (name, scene) in cases {
        let e = run_wound(&scene, &mut |_, _, _, _| {})
            .err()
            .expect(name)
            .to_string();
        assert!(e.contains(name), "{name}: {e}");
    }
    let mut scene = base;
    scene.newton.line_search = Some(monolayer::solver::Armijo {
        min_step: 0.0,
        ..Default::default()
    });
    let e = run_wound(&scene, &mut |_, _, _, _| {})
        .err()
        .expect("min_step")
        .to_string();
    assert!(e.contains("newton.min_step"), "{e}");
}

/// On the fixed topology `r_A` is converged in the time step (docs/
/// STABILITY.md, "The wound-area ratio `r_A` against `Δt`"): halving `Δt` (the
/// step counts doubled, the physical times the same) moves it by less
/// than 0.5 % of the unwounded area at t = 3.0, 3.5 and 4.0, and never
/// jumps by 10 % in a step.
#[test]
fn s7_fixed_wound_ratio_is_converged_in_the_time_step() {
    let at = |f: usize| {
        let mut s = WoundHealing::s7(10, 5, None);
        s.spec.dt /= f as f64;
        s.contract_steps *= f;
        s.ring_delay *= f;
        s.heal_steps *= f;
        let r = run(&s);
        let ratio = |t: f64| {
            r.steps
                .iter()
                .min_by(|a, b| (a.time - t).abs().total_cmp(&(b.time - t).abs()))
                .unwrap()
                .wound_ratio
        };
        let wounded: Vec<f64> = r
            .steps
            .iter()
            .map(|s| s.wound_ratio)
            .filter(|v| v.is_finite())
            .collect();
        let jump = wounded
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        ([ratio(3.0), ratio(3.5), ratio(4.0)], jump)
    };
    let (coarse, jump_coarse) = at(1);
    let (fine, jump_fine) = at(2);
    eprintln!("r_A at t = 3, 3.5, 4: Δt = 0.05 {coarse:?}, Δt = 0.025 {fine:?}");
    for (c, f) in coarse.iter().zip(&fine) {
        assert!((c - f).abs() < 5e-3, "{c} vs {f}");
    }
    assert!(
        jump_coarse < 0.1 && jump_fine < 0.1,
        "{jump_coarse}, {jump_fine}"
    );
}

/// A wound anywhere (issue 40, item 4): `wound.centre_x`/`centre_y` put
/// the disc of ablated cells off the centre. S7 remodelled (the default
/// run) with the wound at (3, 6), three cells from the left boundary and
/// four from the top: the five cells ablated are those whose nodes lie
/// nearest that point, the run ends at step 102 with no step left inverted,
/// and the wound recoils then closes (final `r_A` 15.6 % measured, 3.5 %
/// for the central wound: the clamped boundary nearby holds it open).
#[test]
fn s7_with_an_off_centre_wound_runs_to_the_end() {
    use monolayer::run::builtin_with;
    use monolayer::scene_file::Override;
    use monolayer::scenes::Scene;
    let sets: Vec<Override> = ["wound.centre_x=3", "wound.centre_y=6"]
        .iter()
        .map(|s| Override::parse(s).unwrap())
        .collect();
    let Scene::Wound(scene) = builtin_with("s7", &sets).unwrap() else {
        panic!("s7 is a wound scene");
    };
    assert_eq!(scene.centre, Some([3.0, 6.0]));
    let run = run(&scene);
    assert_eq!(run.steps.len(), 102);
    let start = &run.tissue.nodes;
    let d = |i: u32| {
        let p = start[i as usize];
        (p[0] - 3.0).hypot(p[1] - 6.0)
    };
    let farthest = run.ablated.iter().map(|&i| d(i)).fold(0.0, f64::max);
    assert_eq!(run.ablated.len(), 5);
    assert!(farthest < 1.6, "an ablated node {farthest} from (3, 6)");
    let (recoil, closed) = (
        run.steps
            .iter()
            .map(|s| s.wound_ratio)
            .filter(|r| r.is_finite())
            .fold(0.0, f64::max),
        final_ratio(&run),
    );
    assert!(
        recoil > 1.0 && closed < 0.3,
        "r_A peaks at {recoil}, ends at {closed}"
    );
    assert!(
        run.steps
            .iter()
            .all(|s| s.inverted_triangles == 0 && s.nonpositive_cells == 0),
        "a step left the tissue inverted"
    );
    // the central wound's cells are others
    let central = run_wound(&WoundHealing::s7(10, 5, None), &mut |_, _, _, _| {});
    assert_ne!(central.unwrap().ablated, run.ablated);
}
