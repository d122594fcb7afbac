//! The `monolayer` command line as a user runs it.

use std::process::Command;

fn monolayer(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_monolayer"))
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn check_tangents_json_reports_every_element_within_bounds() {
    let out = monolayer(&["check-tangents", "--json", "--samples", "40"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    assert_eq!(doc["passed"], true);
    let elements = doc["elements"].as_array().unwrap();
    let names: Vec<&str> = elements
        .iter()
        .map(|e| e["element"].as_str().unwrap())
        .collect();
    for kind in [
        "nodal_bar",
        "vertex_bar",
        "cell_area",
        "xi_penalty",
        "nodal_load",
    ] {
        assert!(
            names.iter().any(|n| n.starts_with(kind)),
            "{kind} missing from {names:?}"
        );
    }
    for e in elements {
        assert_eq!(e["samples"], 40);
        assert!(e["has_hand"].as_bool().unwrap());
        for key in [
            "residual_hand_vs_ad",
            "tangent_hand_vs_ad",
            "residual_ad_vs_full_ad",
            "tangent_ad_vs_full_ad",
        ] {
            assert!(
                e[key].as_f64().unwrap() < 1e-10,
                "{}: {key} = {}",
                e["element"],
                e[key]
            );
        }
        for key in ["residual_ad_vs_fd", "tangent_ad_vs_fd"] {
            assert!(
                e[key].as_f64().unwrap() < 1e-6,
                "{}: {key} = {}",
                e["element"],
                e[key]
            );
        }
    }
}

#[test]
fn check_tangents_exits_non_zero_when_a_bound_is_exceeded() {
    // round-off alone exceeds a bound of 1e-30: the command must say so
    let out = monolayer(&["check-tangents", "--samples", "5", "--exact-bound", "1e-30"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("FAIL"));
}

#[test]
fn default_run_solves_and_unknown_scene_is_a_clear_error() {
    let out = monolayer(&[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("converged"));
    let out = monolayer(&["run", "no-such-scene"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown scene 'no-such-scene'"));
}
