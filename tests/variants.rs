//! The source's own variants of its scenes run to the end (issue 37,
//! acceptance (e)): `s4-keep` (S4 on the half-cylinder, new bars keeping
//! `L_0`) at seeds other than the built-in one, whose sheet passes through
//! mechanisms and tears under re-triangulation if let. Each run must reach
//! its last step with every step an equilibrium, not a penalised state.

use monolayer::remodel::RestPolicy;
use monolayer::scenes::pull::S3Material;
use monolayer::scenes::stretch::{Stretch, run_surface_stretch};

/// `s4-keep` at `seed`: asserts it runs its 100 steps, that every step's
/// nodal equilibrium measure `E_D` is at round-off (≤ 1e-12; measured
/// 1.7e-14 to 4.8e-14 at seeds 1–5, where a penalised state kept as
/// converged had 3.7e-3). (The run's final state is not checked: it is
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
            s.e_nodal <= 1e-12,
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
