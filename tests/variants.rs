//! The source's own variants of its scenes run to the end (issue 37,
//! acceptance (e)): `s4-keep` (S4 on the half-cylinder, new bars keeping
//! `L_0`) at seeds other than the built-in one, whose sheet passes through
//! mechanisms and tears under re-triangulation if let. Each run must reach
//! its last step with every step an equilibrium, not a penalised state.
//! And the cells of the source's table 4.2 (S5 on 81 cells, as `monolayer
//! bench --table` runs them; issue 38): which run their 60 steps unfolded,
//! which are refused (MODEL.md §12b.8, §12b.10), and the strictly zero
//! nodal network as the finding §12b.8 reports.

use monolayer::remodel::RestPolicy;
use monolayer::scenes::pull::S3Material;
use monolayer::scenes::stretch::{Stretch, run_surface_stretch};

/// `s4-keep` at `seed`: asserts it runs its 100 steps, that every step's
/// nodal equilibrium measure `E_D` meets the solver's absolute 1e-10
/// (measured up to 1.6e-11 at seeds 1–5, since Newton may stop on the
/// estimated next step; a penalised state kept as converged had 3.7e-3). (The run's final state is not checked: it is
/// the last step's equilibrium carried onto the topology of the
/// remodelling after it, whose new bars keep `L_0` and pull.)
fn s4_keep_runs_to_an_equilibrium(seed: u64) {
    let scene = Stretch {
        seed,
        ..Stretch::s4(S3Material::Elastic, Some(RestPolicy::Keep))
    };
    let run = run_surface_stretch(&scene).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    assert_eq!(run.steps.len(), 100, "seed {seed}");
    for s in &run.steps {
        assert!(
            s.e_nodal <= 1e-10,
            "seed {seed}, step {}: E_D = {:.3e}",
            s.step,
            s.e_nodal
        );
    }
}

/// Seed 1 failed at step 98 of 100 (‖g‖ = 1.7e-3 after 50 iterations: a
/// mechanism, 520 iterations in that step now); seed 2 ran.
#[test]
fn s4_keep_seeds_1_and_2_run_to_an_equilibrium() {
    for seed in [1, 2] {
        s4_keep_runs_to_an_equilibrium(seed);
    }
}

/// Seed 4 failed at step 100 (its nodes could not be embedded after a
/// re-triangulation tore the sheet into 77 pieces), seed 5 at step 92
/// (the soft-mode eigen-solve, then plain Newton at ‖g‖ = 1.4e-10 after
/// 50 iterations).
#[test]
fn s4_keep_seeds_4_and_5_run_to_an_equilibrium() {
    for seed in [4, 5] {
        s4_keep_runs_to_an_equilibrium(seed);
    }
}

/// `k_D` of table 4.2's vertex-only cells, `k_V = 1` (MODEL.md §12b.8:
/// the source inhibits a network by scaling its stiffness by 10⁻⁶).
const INHIBITED: f64 = 1e-6;

/// One cell of table 4.2 as `monolayer bench --table` runs it
/// (`src/bench/scenes.rs`, `table_4_2`): S5 (30 % in 60 steps) with the
/// networks (`k_D`, `k_V`), `λ_A = 5 max(k)` or 0, and remodelling
/// (refresh, the full consistent map, cells keeping their pressure, 200
/// iterations) or a fixed topology.
fn table_cell(k_nodal: f64, k_vertex: f64, remodel: bool, areas: bool) -> Stretch {
    use monolayer::pipeline::Remodel;
    use monolayer::remodel::{MapNetworks, MapVariant};
    use monolayer::tissue::AreaTransfer;
    let lambda = if areas {
        5.0 * k_nodal.max(k_vertex)
    } else {
        0.0
    };
    let mut scene = Stretch::s5(k_nodal, k_vertex, lambda);
    if remodel {
        scene.newton.max_iterations = 200;
        scene.remodel = Some(Remodel {
            policy: RestPolicy::Refresh,
            map: Some((MapNetworks::Full, MapVariant::Consistent)),
            scope: Default::default(),
        });
        scene.spec.area_transfer = AreaTransfer::KeepPressure;
    }
    scene
}

fn per_step(mut scene: Stretch) -> Stretch {
    scene.spec.remodel_events = monolayer::tissue::RemodelEvents::PerStep;
    scene
}

/// Steps with a nodal triangle inverted or a cell of area ≤ 0.
fn folded_steps(run: &monolayer::scenes::stretch::StretchRun) -> usize {
    run.steps
        .iter()
        .filter(|s| s.inverted_triangles != Some(0) || s.nonpositive_cells != Some(0))
        .count()
}

/// Table 4.2's 12 cells run their 60 steps, the vertex-only ones with
/// `k_D = 10⁻⁶ k_V` (MODEL.md §12b.8): the three networks × fixed and
/// remodelled (the events inside the step) × λ_A = 0 and > 0. None of the
/// remodelled ones has a folded step. On the fixed topology the
/// vertex-only tissue folds, reported as that topology's physics (MODEL.md
/// §12b.10), not refused: at λ_A = 0 in 27 steps (from step 34, 12 nodal
/// triangles at the end), at λ_A = 5 in 6 (from step 55, 3 at the end);
/// the nodal-only and hybrid cells do not fold.
///
/// The remodelled vertex-only cells meet flip cycles: quads at the gripped
/// columns whose flip moves the equilibrium back across their own
/// in-circle test. A step's event search ends at a diagonal born a second
/// time in the step (src/pipeline/events.rs), the rest left to the remodel
/// stage after the step; before that guard every step spent the 16 events
/// a step may (λ_A = 0: 5237 nodal bar events and 4278 Newton iterations
/// against 1199 and 355 once per step) and the λ_A > 0 cell was refused
/// folded at step 31. Measured with it (printed): λ_A = 0 1679 nodal bar
/// events (1199 once per step), 1506 iterations (355), final reaction
/// 2.018609 (2.014894: 0.5 % asserted); λ_A = 5 1079 events (811), 811
/// iterations (239), final reaction 1.996081, 11.5 % below once per step's
/// 2.255600 (a finding: the two updates take different paths through the
/// cycles; 15 % asserted). Fewer than twice the events of once per step is
/// asserted (the cycle gave 4.4×).
#[test]
fn table_4_2_cells_run_their_60_steps() {
    use monolayer::scenes::stretch::run_stretch;
    for (networks, kd, kv) in [
        ("nodal only", 1.0, 0.0),
        ("vertex only", INHIBITED, 1.0),
        ("nodal + vertex", 1.0, 0.1),
    ] {
        for (remodel, areas) in [(true, false), (true, true), (false, false), (false, true)] {
            let what = format!("{networks}, remodelled {remodel}, areas {areas}");
            let run = run_stretch(&table_cell(kd, kv, remodel, areas))
                .unwrap_or_else(|e| panic!("{what}: {e}"));
            assert_eq!(run.steps.len(), 60, "{what}");
            let folded = folded_steps(&run);
            eprintln!("{what}: {folded} folded steps of 60");
            if networks == "vertex only" && !remodel {
                // the fixed topology's folds are its physics, reported
                // (MODEL.md §12b.10)
                assert!(folded > 0, "{what}: no fold: update the doc");
            } else {
                assert_eq!(folded, 0, "{what}");
            }
            let last = run.steps.last().unwrap();
            assert!(
                last.reaction.is_finite() && last.reaction > 0.0,
                "{what}: final reaction {}",
                last.reaction
            );
            if networks == "vertex only" && remodel {
                let once = run_stretch(&per_step(table_cell(kd, kv, true, areas))).unwrap();
                let events = |r: &monolayer::scenes::stretch::StretchRun| -> usize {
                    r.steps.iter().map(|s| s.nodal_events).sum()
                };
                let iterations = |r: &monolayer::scenes::stretch::StretchRun| -> usize {
                    r.steps.iter().map(|s| s.iterations).sum()
                };
                let r_once = once.steps.last().unwrap().reaction;
                eprintln!(
                    "{what}: final reaction {:.6} (once per step {r_once:.6}); nodal events {} ({} once per step); Newton iterations {} ({})",
                    last.reaction,
                    events(&run),
                    events(&once),
                    iterations(&run),
                    iterations(&once),
                );
                let tolerance = if areas { 0.15 } else { 5e-3 };
                assert!(
                    (last.reaction / r_once - 1.0).abs() < tolerance,
                    "{what}: in-step {} against once per step {r_once}",
                    last.reaction
                );
                assert!(
                    events(&run) < 2 * events(&once),
                    "{what}: {} events against {} once per step: a flip cycle",
                    events(&run),
                    events(&once)
                );
            }
        }
    }
}

/// A finding, not a table cell (MODEL.md §12b.8): the inhibited nodal
/// network is inhibited on a fixed topology only. There its energy at the
/// end of the vertex-only, λ_A = 0 cell is 3.0e-5 (the vertex network's
/// 2.92); remodelled with the full map it ends with 7.57 against the
/// vertex network's 1.20 (once per step: 7.44 against 1.15) — the map
/// sets the mapped forces on the 10⁻⁶-stiff bars too, whose rest lengths
/// shrink to carry them. (With the split map or none, where the nodal
/// network stays inhibited, the remodelled cell is refused folded at steps
/// 27–29 and 11–19: docs/STABILITY.md.)
#[test]
fn table_4_2_the_full_map_loads_the_inhibited_nodal_network() {
    use monolayer::scenes::stretch::run_stretch;
    let end = |scene: Stretch| {
        let run = run_stretch(&scene).unwrap();
        assert_eq!(run.steps.len(), 60);
        run.steps.last().unwrap().energies.clone()
    };
    let fixed = end(table_cell(INHIBITED, 1.0, false, false));
    let remodelled = end(per_step(table_cell(INHIBITED, 1.0, true, false)));
    eprintln!(
        "E_D / E_V at the end: fixed {:.3e} / {:.4}, remodelled (once per step) {:.4} / {:.4}",
        fixed.nodal, fixed.vertex, remodelled.nodal, remodelled.vertex
    );
    assert!(fixed.nodal < 1e-4 && fixed.vertex > 2.5);
    assert!(remodelled.nodal > 3.0 * remodelled.vertex);
}

/// The strictly zero nodal network (`k_D = 0`, `k_V = 1`), remodelled as
/// table 4.2's cells are: the finding MODEL.md §12b.8 reports instead of a
/// cell — no stable path. With the events inside the step both are refused
/// folded (measured: λ_A = 0 at step 26, 1 nodal triangle; λ_A = 5 at
/// step 23, 9); once per step both run 60 steps, folded at 23 and 37 of
/// them. (`monolayer run s5-remodel` with the same keys and
/// `tissue.nodal[0].k=0` takes another path: refused at steps 28 and 8,
/// once per step folded at 11 and 44 steps — a mechanism's path.)
#[test]
fn table_4_2_a_strictly_zero_nodal_network_has_no_unfolded_path() {
    use monolayer::scenes::stretch::run_stretch;
    for areas in [false, true] {
        let scene = table_cell(0.0, 1.0, true, areas);
        let refused = run_stretch(&scene).err();
        assert!(
            matches!(
                refused,
                Some(monolayer::pipeline::SceneError::Inverted { .. })
            ),
            "areas {areas}: {refused:?}"
        );
        eprintln!("k_D = 0, areas {areas}, in the step: {refused:?}");
        let run = run_stretch(&per_step(scene)).unwrap();
        assert_eq!(run.steps.len(), 60, "areas {areas}");
        let folded = folded_steps(&run);
        eprintln!("k_D = 0, areas {areas}, once per step: {folded} folded steps of 60");
        assert!(
            folded > 0,
            "areas {areas}: no folded step: update §12b.8's finding"
        );
    }
}
