//! S2, the 3D cell aggregate: a frozen network responds linearly, a
//! Delaunay-updated one does not, and smoothly where the 2D S1 jumps.

mod common;
use common::r_squared;

use monolayer::scenes::aggregate::{AggregateExtension, AggregateStep, run_aggregate};
use monolayer::scenes::extension::{Extension, run_extension};

/// The largest step-to-step change of the slope `Δd/ΔF` of a curve,
/// relative to its mean slope.
fn largest_slope_jump(curve: &[(f64, f64)]) -> f64 {
    let slopes: Vec<f64> = curve
        .windows(2)
        .map(|w| (w[1].1 - w[0].1) / (w[1].0 - w[0].0))
        .collect();
    let mean = (curve[curve.len() - 1].1 - curve[0].1) / (curve[curve.len() - 1].0 - curve[0].0);
    slopes
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max)
        / mean
}

#[test]
fn s2_frozen_is_linear_dynamic_is_not_and_smoother_than_s1() {
    let curve = |s: &[AggregateStep]| {
        s.iter()
            .map(|s| (s.force, s.displacement))
            .collect::<Vec<_>>()
    };
    let frozen = run_aggregate(&AggregateExtension::s2(false)).unwrap();
    let dynamic = run_aggregate(&AggregateExtension::s2(true)).unwrap();
    assert_eq!(frozen.steps.len(), 80);
    assert_eq!(frozen.tissue.nodes.len(), 225);
    let r2 = r_squared(&curve(&frozen.steps));
    // the reaction on the clamped face balances the applied force
    for s in &frozen.steps {
        assert!(
            (s.reaction + s.force).abs() < 1e-8 * s.force.max(1.0),
            "{s:?}"
        );
    }
    assert!(frozen.steps.iter().all(|s| s.events == 0));
    let events: usize = dynamic.steps.iter().map(|s| s.events).sum();
    // non-linear: the remodelled compliance relative to the frozen one,
    // 1 before the first neighbour change, grows with the force
    let ratio: Vec<f64> = frozen
        .steps
        .iter()
        .zip(&dynamic.steps)
        .map(|(f, d)| d.displacement / f.displacement)
        .collect();
    let first_event = dynamic.steps.iter().position(|s| s.events > 0).unwrap_or(0);
    let (f_end, d_end) = (
        frozen.steps.last().unwrap().displacement,
        dynamic.steps.last().unwrap().displacement,
    );
    let jump_3d = largest_slope_jump(&curve(&dynamic.steps));
    let s1 = run_extension(&Extension::s1(true)).unwrap();
    let jump_2d = largest_slope_jump(
        &s1.iter()
            .map(|s| (s.force, s.displacement))
            .collect::<Vec<_>>(),
    );
    eprintln!(
        "S2: frozen R² {r2:.7}, dynamic/frozen displacement {:.4} at step 1 (first event after step {}), {:.4} at step 40, {:.4} at step 80; {events} bar events; final displacement frozen {f_end:.4}, dynamic {d_end:.4}; largest slope jump / mean slope: 3D {jump_3d:.4}, 2D S1 {jump_2d:.4}",
        ratio[0],
        first_event + 1,
        ratio[39],
        ratio[79]
    );
    assert!(r2 > 0.9999, "frozen R² = {r2}");
    assert!(events > 0, "the dynamic topology must change");
    assert!(d_end > 1.02 * f_end, "remodelling must soften the response");
    assert!(
        (ratio[0] - 1.0).abs() < 1e-9,
        "identical until a neighbour changes"
    );
    assert!(ratio[79] > ratio[39] && ratio[39] > 1.01, "{ratio:?}");
    assert!(jump_3d < jump_2d, "3D jump {jump_3d} vs 2D {jump_2d}");
}

/// `monolayer run s2-remodel` draws the source's Fig. 4.2: the remodelled
/// displacement curve against the frozen one of the same ramp.
#[test]
fn s2_remodel_draws_frozen_against_dynamic() {
    use monolayer::scenes::aggregate::final_ratio;
    let out = std::env::temp_dir().join(format!("monolayer-s2-fig42-{}", std::process::id()));
    let summary = monolayer::run::run_scene("s2-remodel", &out, |_| {}).unwrap();
    assert!(summary.files.iter().any(|f| f == "frozen_dynamic.png"));
    let png = std::fs::read(out.join("frozen_dynamic.png")).unwrap();
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 10_000,
        "{}",
        png.len()
    );
    // the ratio the legend states
    let curve = |s: &[AggregateStep]| {
        s.iter()
            .map(|s| (s.force, s.displacement))
            .collect::<Vec<_>>()
    };
    let dynamic = run_aggregate(&AggregateExtension::s2(true)).unwrap();
    let frozen = run_aggregate(&AggregateExtension::s2(true).frozen()).unwrap();
    let (d, f) = (curve(&dynamic.steps), curve(&frozen.steps));
    let ratio = final_ratio(&d, &f).unwrap();
    eprintln!("S2 at force 4: final displacement dynamic / frozen {ratio:.4}");
    assert_eq!(ratio, d[79].1 / f[79].1);
    assert!(ratio > 1.02 && ratio < 1.2, "{ratio}");
    assert_eq!(final_ratio(&d[..40], &f), None, "a run stopped early");
    std::fs::remove_dir_all(&out).ok();
}
