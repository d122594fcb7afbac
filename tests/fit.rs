//! Fitting a model's series to data (issue #41 item 2, docs/SENSITIVITY.md
//! "Fitting"): the source's fit of S8's single element (Fig. 4.18),
//! its `k`–`γ` degeneracy, recovery from noisy data within the reported
//! standard errors, and `monolayer fit`'s errors and files.

use monolayer::fit::{Data, FitParam, HeldBar, SceneForward, fit};
use monolayer::scenes::single_bar::s8_single_bar;
use rand::{Rng, SeedableRng};
use std::process::Command;

/// The source's power-law curve `σ(t) = A t^(−α) + B` (its stated
/// parameters, MODEL.md §4) at 40 times over its 20 s.
fn source_curve() -> Data {
    let rel = s8_single_bar();
    let times: Vec<f64> = (0..40).map(|i| 1.5 + 0.5 * f64::from(i)).collect();
    let values = times.iter().map(|&t| rel.stress(t)).collect();
    Data::new(times, values, None, "the source's curve").unwrap()
}

fn bounds(start: [f64; 4]) -> Vec<FitParam> {
    vec![
        FitParam::new("bar.gamma", 50.0, 20000.0).starting_at(start[1]),
        FitParam::new("bar.eps_c", 1e-4, 0.05).starting_at(start[2]),
        FitParam::new("bar.n", 2.0, 20.0).starting_at(start[3]),
    ]
}

/// `N(0, 1)` samples (Box–Muller) from a seeded generator.
fn gaussian(rng: &mut rand::rngs::StdRng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random_range(f64::EPSILON..1.0), rng.random());
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// With `k` fixed at the source's 0.011, the fit from `γ × 1.3`,
/// `ε_c × 0.8`, `n × 1.15` recovers `γ = 1000`, `ε_c = 0.005`, `n = 6.4`
/// within 1 % (the held bar follows the closed form to ~10⁻⁵, so the fit
/// does to ~10⁻⁴), in at most 25 iterations, every parameter identifiable.
#[test]
fn the_source_fit_recovers_gamma_eps_c_and_n_with_k_fixed() {
    let mut bar = HeldBar::s8();
    let truth = bar.params;
    assert_eq!(truth, [0.011, truth[1], truth[2], truth[3]]);
    assert!((truth[1] - 1000.0).abs() < 1e-9 && (truth[2] - 0.005).abs() < 1e-15);
    assert!((truth[3] - 6.4).abs() < 1e-12);
    let start = [truth[0], truth[1] * 1.3, truth[2] * 0.8, truth[3] * 1.15];
    let r = fit(&mut bar, &bounds(start), &source_curve()).unwrap();
    for (j, key) in r.keys.iter().enumerate() {
        let (got, want) = (r.values[j], truth[j + 1]);
        assert!(
            (got / want - 1.0).abs() < 0.01,
            "{key}: {got} against the source's {want} ({r:?})"
        );
    }
    assert!(r.iterations <= 25, "{} iterations", r.iterations);
    // of full rank (relative singular values 2.0e-2 … 3.0e-6), though the
    // three are correlated (|ρ| up to 0.998: 20 s is 1.1 decades of t^(−α))
    assert!(!r.rank_deficient, "{:?}", r.singular_values);
    assert!(r.stderr.is_some());
    eprintln!(
        "k fixed: {:?} in {} iterations ({} runs), max |ρ| {:.4}, singular values {:?}",
        r.values, r.iterations, r.evaluations, r.max_correlation, r.singular_values
    );
}

/// With `k` free too, the curve depends on `A = k (γ/α)^(−α)`, `α`,
/// `B = ε_c k` only: the fit flags the degeneracy (a rank-deficient
/// Jacobian or a `k`–`γ` correlation above 0.99) instead of reporting
/// `k` as determined.
#[test]
fn with_k_free_the_fit_reports_the_k_gamma_degeneracy() {
    let mut bar = HeldBar::s8();
    let truth = bar.params;
    let mut params = vec![FitParam::new("bar.k", 1e-3, 0.1).starting_at(truth[0] * 0.8)];
    params.extend(bounds([
        0.0,
        truth[1] * 1.3,
        truth[2] * 0.8,
        truth[3] * 1.15,
    ]));
    let r = fit(&mut bar, &params, &source_curve()).unwrap();
    assert!(!r.identifiable(), "{r:?}");
    let k_gamma = r.correlation.as_ref().map(|c| c[0][1].abs());
    // the relative singular values span 2e-2 … 6e-11 (ratio 3e-9 < 1e-8),
    // against 2e-2 … 3e-6 with k fixed
    assert!(
        r.rank_deficient || k_gamma.is_some_and(|c| c > 0.9999),
        "k–γ correlation {k_gamma:?}, singular values {:?}",
        r.singular_values
    );
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("rank-deficient") || w.contains("`bar.k` and `bar.gamma`")),
        "{:?}",
        r.warnings
    );
    eprintln!(
        "k free: k–γ correlation {k_gamma:?}, singular values {:?}, warnings {:?}",
        r.singular_values, r.warnings
    );
}

/// 2 % noise: `y_i (1 + 0.02 ξ_i)`, `ξ_i` seeded standard Gaussians, and
/// `σ_i = 0.02 |y_i|` given with the data.
fn noisy(times: &[f64], values: &[f64], seed: u64) -> Data {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let noisy = values
        .iter()
        .map(|v| v * (1.0 + 0.02 * gaussian(&mut rng)))
        .collect();
    let sigmas = values.iter().map(|v| 0.02 * v.abs()).collect();
    Data::new(times.to_vec(), noisy, Some(sigmas), "noisy").unwrap()
}

/// S8's hybrid network (power-law nodal bars, double-branched vertex
/// bars; on a 6×6 grid and held 40 steps of its 240 to stay fast): its
/// reaction with 2 % seeded noise, fitted in the nodal `γ` and `ε_c` from
/// ×1.3 and ×0.8, has the truth within 2 reported standard errors, in at
/// most 25 iterations. The reaction over 10 s determines them loosely
/// (seed 7: γ = 594 ± 119, ε_c = 0.0091 ± 0.0035, |ρ| = 0.990): the
/// standard errors say so, rather than a spuriously precise value.
#[test]
fn s8_reaction_with_noise_recovers_the_nodal_rate_and_strain() {
    let overrides: Vec<_> = ["geometry.grid=6", "loading.hold_steps=40"]
        .iter()
        .map(|o| monolayer::scene_file::Override::parse(o).unwrap())
        .collect();
    let (_, scene) = monolayer::run::scene_of("s8", &overrides).unwrap();
    let mut forward = SceneForward::new(&scene, "reaction").unwrap();
    let keys = [
        "tissue.nodal[0].gamma".to_string(),
        "tissue.nodal[0].eps_c".to_string(),
    ];
    use monolayer::fit::Forward;
    let truth = [
        forward.value(&keys[0]).unwrap(),
        forward.value(&keys[1]).unwrap(),
    ];
    assert_eq!(truth, [450.0, 0.004]);
    let clean = forward.curve(&keys, &truth).unwrap();
    let data = noisy(&clean.times, &clean.values, 7);
    let params = [
        FitParam::new(&keys[0], 45.0, 4500.0).starting_at(truth[0] * 1.3),
        FitParam::new(&keys[1], 4e-4, 0.04).starting_at(truth[1] * 0.8),
    ];
    let r = fit(&mut forward, &params, &data).unwrap();
    let se = r.stderr.clone().expect("full rank");
    eprintln!(
        "s8: {:?} ± {se:?} (truth {truth:?}), ρ = {:.4}, {} iterations, {} runs",
        r.values, r.max_correlation, r.iterations, r.evaluations
    );
    assert!(r.iterations <= 25, "{} iterations", r.iterations);
    for j in 0..2 {
        let (got, want) = (r.values[j], truth[j]);
        assert!(
            (got - want).abs() <= 2.0 * se[j] && se[j] < want,
            "{}: {got} ± {} against {want}",
            keys[j],
            se[j]
        );
    }
}

/// S5 (fixed topology, 20 of its 60 steps, the same increments): the
/// reaction with 2 % seeded noise fitted in `k_D` from ×1.3, for 30
/// seeds: each within 3 % (the standard error is ≈ 0.5 %) in at most 25
/// iterations, and the truth within 2 reported standard errors in at least
/// 26 of the 30 (a 95 % interval each: fewer than 26 has probability
/// 1.6 %; standard errors √2 too small would make it ~19 of 30). Over 150
/// seeds (1000…1149) it was 143, the errors' RMS 0.0052 against the
/// standard errors' 0.0051; seeds 1…20 alone gave 16 of 20.
/// `k_D` with `k_V` is not identifiable from the reaction alone (|ρ| >
/// 0.99), which the fit reports.
#[test]
fn s5_reaction_with_noise_recovers_the_nodal_stiffness() {
    let overrides: Vec<_> = ["loading.steps=20", "loading.stretch=0.1"]
        .iter()
        .map(|o| monolayer::scene_file::Override::parse(o).unwrap())
        .collect();
    let (_, scene) = monolayer::run::scene_of("s5", &overrides).unwrap();
    let mut forward = SceneForward::new(&scene, "reaction").unwrap();
    let keys = [
        "tissue.nodal[0].k".to_string(),
        "tissue.vertex[0].k".to_string(),
    ];
    use monolayer::fit::Forward;
    let clean = forward.curve(&keys[..1], &[1.0]).unwrap();
    let mut covered = 0;
    for seed in 1000..1030 {
        let data = noisy(&clean.times, &clean.values, seed);
        let params = [FitParam::new(&keys[0], 0.05, 20.0).starting_at(1.3)];
        let r = fit(&mut forward, &params, &data).unwrap();
        let se = r.stderr.as_ref().expect("full rank")[0];
        assert!(r.iterations <= 25, "{} iterations", r.iterations);
        let error = (r.values[0] - 1.0).abs();
        assert!(
            error < 0.03 && se < 0.01,
            "seed {seed}: {} ± {se}",
            r.values[0]
        );
        covered += usize::from(error <= 2.0 * se);
    }
    eprintln!("s5: the truth within 2 standard errors in {covered} of 30 fits");
    assert!(covered >= 26, "{covered} of 30");
    // both networks' stiffnesses: flagged as correlated
    let data = noisy(&clean.times, &clean.values, 1);
    let params = [
        FitParam::new(&keys[0], 0.05, 20.0).starting_at(1.3),
        FitParam::new(&keys[1], 0.005, 2.0).starting_at(0.08),
    ];
    let r = fit(&mut forward, &params, &data).unwrap();
    assert!(!r.identifiable() && r.max_correlation > 0.99, "{r:?}");
}

fn monolayer(args: &[&str], dir: &std::path::Path) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_monolayer"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout),
    )
}

/// `monolayer fit`: bad input is an error naming its cause, before any
/// run; a fit writes its files and the fitted scene file runs.
#[test]
fn the_fit_command_names_bad_input_and_writes_a_runnable_scene() {
    let dir = std::env::temp_dir().join(format!("monolayer-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| std::fs::write(dir.join(name), text).unwrap();
    write("ok.csv", "time,reaction\n1,0.01\n2,0.02\n3,0.03\n");
    write("nan.csv", "1,0.01\n2,NaN\n");
    write("late.csv", "1,0.01\n2,0.02\n500,0.03\n");
    let short = ["--set", "loading.steps=6", "--set", "loading.stretch=0.03"];
    let cases: &[(&[&str], &str)] = &[
        (
            &[
                "--data",
                "ok.csv",
                "--column",
                "wound_ratio",
                "--params",
                "tissue.nodal[0].k=0.1:10",
            ],
            "`wound_ratio` is not a column",
        ),
        (
            &[
                "--data",
                "ok.csv",
                "--column",
                "reaction",
                "--params",
                "tissue.foo=0.1:10",
            ],
            "tissue.foo",
        ),
        (
            &[
                "--data",
                "ok.csv",
                "--column",
                "reaction",
                "--params",
                "tissue.nodal[0].k=10:0.1",
            ],
            "lo < hi",
        ),
        (
            &[
                "--data",
                "ok.csv",
                "--column",
                "reaction",
                "--params",
                "tissue.nodal[0].k=2:10",
            ],
            "not strictly inside",
        ),
        (
            &[
                "--data",
                "nan.csv",
                "--column",
                "reaction",
                "--params",
                "tissue.nodal[0].k=0.1:10",
            ],
            "not finite",
        ),
        (
            &[
                "--data",
                "late.csv",
                "--column",
                "reaction",
                "--params",
                "tissue.nodal[0].k=0.1:10",
            ],
            "outside the run's span",
        ),
        (
            &[
                "--data",
                "none.csv",
                "--column",
                "reaction",
                "--params",
                "tissue.nodal[0].k=0.1:10",
            ],
            "cannot read the data file",
        ),
    ];
    for (args, wanted) in cases {
        let mut all = vec!["fit", "s5"];
        all.extend_from_slice(args);
        all.extend_from_slice(&short);
        let (ok, text) = monolayer(&all, &dir);
        assert!(
            !ok && text.contains(wanted),
            "{args:?}: wanted `{wanted}` in: {text}"
        );
    }
    // a wound scene: refused, naming what fits
    let (ok, text) = monolayer(
        &[
            "fit",
            "s7-fixed",
            "--data",
            "ok.csv",
            "--column",
            "wound_ratio",
            "--params",
            "tissue.vertex[0].eps_c=0.1:2",
        ],
        &dir,
    );
    assert!(!ok && text.contains("stretch scenes"), "{text}");
    // a fit of S5's reaction made by S5 itself at k_D = 1.2: recovered
    let (_, scene) = monolayer::run::scene_of(
        "s5",
        &[
            monolayer::scene_file::Override::parse("loading.steps=6").unwrap(),
            monolayer::scene_file::Override::parse("loading.stretch=0.03").unwrap(),
        ],
    )
    .unwrap();
    let mut forward = SceneForward::new(&scene, "reaction").unwrap();
    use monolayer::fit::Forward;
    let curve = forward
        .curve(&["tissue.nodal[0].k".to_string()], &[1.2])
        .unwrap();
    let mut csv = String::from("time,reaction\n");
    for (t, v) in curve.times.iter().zip(&curve.values) {
        csv += &format!("{t:e},{v:e}\n");
    }
    write("s5.csv", &csv);
    let mut args = vec![
        "fit",
        "s5",
        "--data",
        "s5.csv",
        "--column",
        "reaction",
        "--params",
        "tissue.nodal[0].k=0.1:10",
        "--out",
        "fitted",
    ];
    args.extend_from_slice(&short);
    let (ok, text) = monolayer(&args, &dir);
    assert!(ok, "{text}");
    let params = std::fs::read_to_string(dir.join("fitted/fit_params.csv")).unwrap();
    let value: f64 = params
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert!((value - 1.2).abs() < 1e-6, "{params}");
    for f in ["fit.csv", "fit.png", "fitted.toml"] {
        assert!(dir.join("fitted").join(f).is_file(), "{f}: {text}");
    }
    let (ok, text) = monolayer(&["run", "fitted/fitted.toml", "--out", "rerun"], &dir);
    assert!(ok, "{text}");
    let series = std::fs::read_to_string(dir.join("rerun/series.csv")).unwrap();
    assert_eq!(series.lines().count(), 7, "{series}");
    std::fs::remove_dir_all(&dir).ok();
}
