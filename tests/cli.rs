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
fn default_run_writes_the_outputs_and_unknown_scene_is_a_clear_error() {
    let out = std::env::temp_dir().join(format!("monolayer-cli-{}", std::process::id()));
    let out_s = out.to_string_lossy().to_string();
    // no scene named: the default, S7 wound healing
    let run = monolayer(&["run", "--out", &out_s]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("scene 's7': 102 steps"), "{stdout}");
    assert!(stdout.contains("final wound-area ratio"), "{stdout}");
    for f in [
        "series.csv",
        "summary.json",
        "frames.pvd",
        "wound_ratio.png",
        "tissue_ablation.png",
        "tissue_ring.png",
        "tissue_final.png",
        "frame_000102.vtu",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&out);
    let truss = monolayer(&["run", "truss"]);
    assert!(truss.status.success() && String::from_utf8_lossy(&truss.stdout).contains("converged"));
    let bad = monolayer(&["run", "no-such-scene"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown scene 'no-such-scene'"));
    let list = monolayer(&["scenes"]);
    assert!(String::from_utf8_lossy(&list.stdout).contains("s5-remodel"));
}

#[test]
fn scene_files_validate_and_run_from_the_command_line() {
    let ok = monolayer(&["validate", "examples/scenes/s5.toml"]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(String::from_utf8_lossy(&ok.stdout).contains("ok — 60 steps"));
    let bad = monolayer(&["validate", "tests/malformed/negative-k.toml"]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("line 15") && err.contains("tissue.vertex[0].k"),
        "{err}"
    );
    let out = std::env::temp_dir().join(format!("monolayer-cli-file-{}", std::process::id()));
    let run = monolayer(&[
        "run",
        "examples/scenes/relax.toml",
        "--out",
        &out.to_string_lossy(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(String::from_utf8_lossy(&run.stdout).contains("scene 'relax': 31 steps"));
    assert!(out.join("series.csv").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_closed_pipe_ends_the_scene_list_quietly() {
    // the reading end closed before the list is written (as `| head -0`
    // does; the process starts in milliseconds, the close is immediate):
    // every write meets a closed pipe
    for _ in 0..3 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_monolayer"))
            .arg("scenes")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let output = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(output.status.success(), "{:?} {stderr}", output.status);
    }
}

#[test]
fn an_oversized_scene_file_is_refused_unread() {
    let path = std::env::temp_dir().join(format!("monolayer-big-{}.toml", std::process::id()));
    let mut text = String::from("[geometry]\n");
    while text.len() <= 2 << 20 {
        text.push_str("# padding padding padding padding padding padding padding\n");
    }
    std::fs::write(&path, &text).unwrap();
    let out = monolayer(&["validate", path.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("larger than 1048576 bytes"), "{stderr}");
    let _ = std::fs::remove_file(&path);
}
