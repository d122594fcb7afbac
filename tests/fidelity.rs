//! What the model does physically in the hard cases, per step (MODEL.md
//! §6: a relaxed vertex stays inside its triangle — enforced by the ξ
//! bound; nodal triangles keep their orientation — counted per step and
//! in the summary, a warning or, when the scene asks, an error).

use monolayer::pipeline::Remodel;
use monolayer::remodel::{MapNetworks, MapVariant, Regularisation, RestPolicy};
use monolayer::scenes::stretch::{Stretch, run_stretch};
use monolayer::scenes::wound::{WoundHealing, run_wound};
use monolayer::tissue::XI_MARGIN;

/// The smallest barycentric coordinate of a relaxed vertex over every
/// converged step of a wound run.
fn smallest(w: &WoundHealing) -> (f64, monolayer::scenes::wound::WoundRun) {
    let run = run_wound(w, &mut |_, _, _, _| {}).unwrap();
    let b = run
        .steps
        .iter()
        .filter_map(|s| s.min_barycentric)
        .fold(f64::INFINITY, f64::min);
    (b, run)
}

#[test]
fn relaxed_vertices_stay_inside_their_triangles() {
    let unbound = |mut s: Stretch| {
        s.spec.xi_bound = false;
        s
    };
    // S6 (k_V = 0.5, λ_ξ = 1e-4): without the bound one boundary vertex
    // ends slightly outside (the audit's −0.012); with it, inside, within
    // the bound's margin by round-off of its stiffness
    let s6 = run_stretch(&Stretch::s6(0.5, Some(1e-4))).unwrap();
    let b = s6.steps[0].min_barycentric.unwrap();
    let free = run_stretch(&unbound(Stretch::s6(0.5, Some(1e-4)))).unwrap();
    let b_free = free.steps[0].min_barycentric.unwrap();
    eprintln!("S6: smallest barycentric coordinate {b:.5} (unbound {b_free:.4})");
    assert!((b_free + 0.0120).abs() < 5e-4, "{b_free}");
    assert!(b >= 0.99 * XI_MARGIN, "{b}");
    // the bound barely moves the result: the reaction within 1e-4
    let (r, r_free) = (s6.steps[0].reaction, free.steps[0].reaction);
    assert!((r - r_free).abs() < 1e-4 * r_free, "{r} vs {r_free}");
    assert_eq!(s6.steps[0].inverted_triangles, Some(0));
    // a plain S5 has no relaxed vertex: nothing to report
    let s5 = run_stretch(&Stretch {
        steps: 2,
        ..Stretch::s5(1.0, 0.1, 5.0)
    })
    .unwrap();
    assert_eq!(s5.steps[1].min_barycentric, None);

    // S7 fixed, remodelled, and on 361 cells: every step's relaxed vertices
    // inside (unbound, S7 fixed ends at −0.263)
    // S7 remodelled as the built-in scene maps (split, regularised)
    let remodel = Some(Remodel {
        policy: RestPolicy::Refresh,
        map: Some((
            MapNetworks::Split,
            MapVariant::Regularised(Regularisation::WOUND),
        )),
        scope: Default::default(),
    });
    for (label, w) in [
        ("S7 fixed", WoundHealing::s7(10, 5, None)),
        ("S7 remodelled", WoundHealing::s7(10, 5, remodel)),
        ("S7 361 cells", WoundHealing::s7(20, 7, None)),
    ] {
        let (b, _) = smallest(&w);
        eprintln!("{label}: smallest barycentric coordinate over every step {b:.5}");
        assert!(b >= 0.99 * XI_MARGIN, "{label}: {b}");
    }
    let mut free = WoundHealing::s7(10, 5, None);
    free.spec.xi_bound = false;
    let (b, s7) = smallest(&free);
    assert!(
        (s7.steps.last().unwrap().min_barycentric.unwrap() + 0.263).abs() < 5e-3,
        "{b}"
    );

    // nodal triangles still invert in S7 fixed, before the ablation
    // (reported, not yet resolved)
    let (_, s7) = smallest(&WoundHealing::s7(10, 5, None));
    let first = s7
        .steps
        .iter()
        .find(|s| s.inverted_triangles > 0)
        .map(|s| s.step);
    let last = s7.steps.last().unwrap();
    eprintln!(
        "S7 fixed: first inverted nodal triangle at step {first:?}, {} of 200 at step {}",
        last.inverted_triangles, last.step
    );
    assert_eq!(first, Some(42));
    assert_eq!(last.inverted_triangles, 11);
}

/// Inversions are counted in the summary and, when the scene asks, fail
/// the run at the first step that has one (its frame written).
#[test]
fn inversions_are_reported_and_can_fail_the_run() {
    use monolayer::run::{RunOptions, run_scene_into};
    use monolayer::scenes::Scene;
    let out = std::env::temp_dir().join(format!("monolayer-inversions-{}", std::process::id()));
    let s7 = WoundHealing::s7(10, 5, None);
    let summary = run_scene_into(
        "s7-fixed",
        &Scene::Wound(s7.clone()),
        &out,
        &mut (),
        |_| {},
        &RunOptions::default(),
    )
    .unwrap();
    let inv = summary.inversions.expect("S7 fixed inverts");
    assert_eq!((inv.first_step, inv.final_inverted_triangles), (42, 11));
    assert_eq!(inv.steps, 102 - 41, "every step from 42 on");
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    assert!(header.contains(&"nonpositive_cells"), "{header:?}");

    let mut strict = s7;
    strict.spec.fail_on_inversion = true;
    let err = run_scene_into(
        "s7-fixed",
        &Scene::Wound(strict),
        &out,
        &mut (),
        |_| {},
        &RunOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("step 42") && err.contains("inverted") && err.contains("fail_on_inversion"),
        "{err}"
    );
    assert!(
        out.join("frame_000042.vtm").is_file(),
        "the offending frame"
    );
    assert!(!out.join("frame_000043.vtm").exists());
    let _ = std::fs::remove_dir_all(&out);
}

/// Why S7 fixed inverts (docs/STABILITY.md, "Inverted nodal triangles in
/// S7"): the contractile vertex network pulls the row of cells next to the
/// clamped boundary inward with nothing on the boundary side to hold it
/// (the first inversion, step 42 of the contraction, at a node next to
/// the boundary); with the outermost cells clamped too that is gone, and
/// what still inverts is at the wound (a corner an ablated cell), once it
/// has closed below 10 % of its area.
#[test]
fn s7_inversions_come_from_the_unanchored_boundary_and_the_crushed_wound() {
    let mut s7 = WoundHealing::s7(10, 5, None);
    s7.clamped_rows = 2;
    let (mut inside, mut outside) = (0usize, 0usize);
    let run = run_wound(&s7, &mut |t, _, u, _| {
        for k in t.inverted_triangle_list(u).unwrap() {
            if t.topology.triangles()[k].iter().any(|&n| t.is_ablated(n)) {
                inside += 1;
            } else {
                outside += 1;
            }
        }
    })
    .unwrap();
    eprintln!(
        "S7 fixed, outermost cells clamped: {inside} inverted (triangle, step) pairs at the wound, {outside} elsewhere; final r_A {:.4}",
        run.steps.last().unwrap().wound_ratio
    );
    assert_eq!(outside, 0);
    assert!(inside > 0, "the closed wound is crushed");
    for s in &run.steps {
        if s.inverted_triangles > 0 {
            assert!(
                s.phase == 2 && s.wound_ratio < 0.1,
                "step {}: r_A {}",
                s.step,
                s.wound_ratio
            );
        }
    }
}
