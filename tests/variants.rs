//! The source's own variants of its scenes run to the end (issue 37,
//! acceptance (e)): `s4-keep` (S4 on the half-cylinder, new bars keeping
//! `L_0`) at seeds other than the built-in one, whose sheet passes through
//! mechanisms and tears under re-triangulation if let. Each run must reach
//! its last step with every step an equilibrium, not a penalised state.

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

/// Table 4.2's vertex-only, remodelled, `λ_A > 0` cell (MODEL.md §12b.8:
/// the nodal network inhibited, `k_D = 10⁻⁶ k_V`; S5 re-triangulated with
/// refresh and the full consistent map, cells keeping their pressure, 200
/// iterations, as `monolayer bench --table` runs it). It failed at step 44
/// (‖g‖ = 7.1e-6 after 200 iterations; with `k_D = 0`, step 28 or 37):
/// its re-triangulations split the tissue in two pieces (nodes or patches
/// sharing no triangle with the rest, held by nothing), and the run now
/// keeps its topology at those 21 re-triangulations. Measured once per
/// step (the source's update, `RemodelEvents::PerStep`): 60 steps, 239
/// iterations, no cut, no folded step, final reaction 2.255600. With the
/// events inside the step (the default) the tissue is folded at the end of
/// step 31 (36 nodal triangles inverted) and refused (MODEL.md §12b.10):
/// the nearly floppy network reaches another branch after a change inside
/// a step (docs/STABILITY.md).
#[test]
fn table_4_2_vertex_only_remodelled_cell_with_areas_runs_to_the_end() {
    use monolayer::pipeline::Remodel;
    use monolayer::remodel::{MapNetworks, MapVariant};
    use monolayer::scenes::stretch::run_stretch;
    use monolayer::tissue::AreaTransfer;
    let mut scene = Stretch::s5(1e-6, 1.0, 5.0);
    scene.newton.max_iterations = 200;
    scene.remodel = Some(Remodel {
        policy: RestPolicy::Refresh,
        map: Some((MapNetworks::Full, MapVariant::Consistent)),
        scope: Default::default(),
    });
    scene.spec.area_transfer = AreaTransfer::KeepPressure;
    let refused = run_stretch(&scene).err();
    assert!(
        matches!(
            refused,
            Some(monolayer::pipeline::SceneError::Inverted { .. })
        ),
        "{refused:?}"
    );
    scene.spec.remodel_events = monolayer::tissue::RemodelEvents::PerStep;
    let run = run_stretch(&scene).unwrap();
    assert_eq!(run.steps.len(), 60);
    assert!(
        run.steps
            .iter()
            .all(|s| s.inverted_triangles == Some(0) && s.nonpositive_cells == Some(0))
    );
    let cuts: u32 = run.steps.iter().map(|s| s.cuts).sum();
    assert_eq!(cuts, 0);
    let reaction = run.steps.last().unwrap().reaction;
    assert!(
        (reaction / 2.2556 - 1.0).abs() < 1e-2,
        "final reaction {reaction}"
    );
}
