//! No scene value makes a run panic or abort: random values for the keys
//! of a stretch and a wound scene — counts up to `i64::MAX` (TOML's
//! largest integer), floats from subnormal to `1e308`, `nan`, `inf` —
//! are validated (a dry run) and, when valid, run with a short time limit
//! and a memory cap; every outcome is a result or a typed error.

use monolayer::run::{RunOptions, dry_run, run_scene_into};
use monolayer::scene_file::parse;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn float() -> impl Strategy<Value = String> {
    prop_oneof![
        30 => (0.0f64..1.0).prop_map(|x| format!("{x:?}")),
        2 => (-2.0f64..0.0).prop_map(|x| format!("{x:?}")),
        1 => Just("0.0".to_string()),
        1 => Just("5e-324".to_string()),
        1 => Just("1e308".to_string()),
        1 => Just("-1e308".to_string()),
        1 => Just("nan".to_string()),
        1 => Just("inf".to_string()),
        1 => (0.0f64..1e6).prop_map(|x| format!("{x:?}")),
    ]
}

fn count() -> impl Strategy<Value = String> {
    prop_oneof![
        30 => (1i64..12).prop_map(|n| n.to_string()),
        1 => Just(i64::MAX.to_string()),
        1 => Just("-1".to_string()),
        1 => (0i64..5000).prop_map(|n| n.to_string()),
        1 => Just("4611686018427387904".to_string()),
    ]
}

fn stretch_scene() -> impl Strategy<Value = String> {
    (
        (count(), float(), count()),
        (float(), float(), float(), float()),
        (float(), float(), float()),
        (float(), count(), count(), count()),
    )
        .prop_map(
            |((grid, amplitude, seed), (area, xi, tol_r, dt), (theta, kd, kv), (stretch, steps, hold, cuts))| {
                format!(
                    "[geometry]\ngrid = {grid}\namplitude = {amplitude}\nseed = {seed}\n\
                     [tissue]\narea_penalty = {area}\nxi_penalty = {xi}\nrelaxed = \"boundary\"\n\
                     tol_r = {tol_r}\ndt = {dt}\ntheta = {theta}\n\
                     [[tissue.nodal]]\nk = {kd}\nlaw = \"elastic\"\n\
                     [[tissue.vertex]]\nk = {kv}\nlaw = \"active\"\ngamma = {theta}\neps_c = {dt}\n\
                     [loading]\nstretch = {stretch}\nsteps = {steps}\nhold_steps = {hold}\nmax_cuts = {cuts}\n"
                )
            },
        )
}

fn wound_scene() -> impl Strategy<Value = String> {
    (
        (count(), float(), count()),
        (count(), count(), float(), count(), float(), count()),
    )
        .prop_map(
            |((grid, amplitude, seed), (contract, ablated, stiffness, delay, factor, heal))| {
                format!(
                    "[geometry]\ngrid = {grid}\namplitude = {amplitude}\nseed = {seed}\n\
                 [tissue]\narea_penalty = 1.0\n\
                 [[tissue.nodal]]\nk = 1.0\nlaw = \"elastic\"\n\
                 [[tissue.vertex]]\nk = 0.1\nlaw = \"active\"\ngamma = 1.0\neps_c = 0.1\n\
                 [wound]\ncontract_steps = {contract}\nablated_cells = {ablated}\n\
                 interior_stiffness = {stiffness}\nring_delay = {delay}\nring_factor = {factor}\n\
                 heal_steps = {heal}\n"
                )
            },
        )
}

/// Parses, dry-runs and (when valid) runs `text`: any panic fails the test
/// (an abort ends it). `Ok(true)` when it was run (to its end or its time
/// limit), `Ok(false)` when the parser or the dry run refused it.
fn exercise(text: &str, out: &std::path::Path) -> Result<bool, String> {
    match run_once(text, out) {
        Ok(ran) => Ok(ran),
        Err(e) if e.is_empty() => Err("an error without a message".into()),
        Err(_) => Ok(true),
    }
}

fn run_once(text: &str, out: &std::path::Path) -> Result<bool, String> {
    let Ok(scene) = parse(text, "generated") else {
        return Ok(false);
    };
    // a small memory cap keeps the runs small: a bigger scene must be
    // refused by the estimate, before anything is allocated
    let cap = Some(0.2e9);
    if let Err(e) = dry_run(&scene, cap, None) {
        return if e.to_string().is_empty() {
            Err(String::new())
        } else {
            Ok(false)
        };
    }
    let options = RunOptions {
        force: true,
        time_limit: Some(0.2),
        max_memory: cap,
        ..RunOptions::default()
    };
    run_scene_into("generated", &scene, out, &mut (), |_| {}, &options)
        .map(|_| true)
        .map_err(|e| e.to_string())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 96,
        rng_seed: RngSeed::Fixed(17),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn no_stretch_scene_value_panics(text in stretch_scene()) {
        let out = std::env::temp_dir().join(format!("monolayer-nopanic-s-{}", std::process::id()));
        prop_assert!(exercise(&text, &out).is_ok());
    }

    #[test]
    fn no_wound_scene_value_panics(text in wound_scene()) {
        let out = std::env::temp_dir().join(format!("monolayer-nopanic-w-{}", std::process::id()));
        prop_assert!(exercise(&text, &out).is_ok());
    }
}

/// The generators reach the runs: a share of the generated scenes pass
/// the dry run and are run (counted over a fixed sample of both kinds).
#[test]
fn generated_scenes_reach_the_run() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let out = std::env::temp_dir().join(format!("monolayer-nopanic-r-{}", std::process::id()));
    let mut ran = 0;
    for _ in 0..40 {
        let text = stretch_scene().new_tree(&mut runner).unwrap().current();
        ran += usize::from(exercise(&text, &out) == Ok(true));
        let text = wound_scene().new_tree(&mut runner).unwrap().current();
        ran += usize::from(exercise(&text, &out) == Ok(true));
    }
    assert!(ran >= 3, "only {ran} of 80 generated scenes were run");
    let _ = std::fs::remove_dir_all(&out);
}
