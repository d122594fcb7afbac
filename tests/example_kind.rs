//! The example scene kind of docs/CONTRIBUTING.md ("A new scene kind"),
//! `examples/ring`: registered in one line, it is a built-in name, is in
//! `template` and `keys`, loads from its scene file, and runs into a run
//! folder as `monolayer run` runs it — its bars stretched by the exact
//! `ε = F R / (2k)`.

#[path = "../examples/ring/kind.rs"]
mod ring;

use monolayer::run::{RunOptions, all_scenes, builtin, builtin_with, run_scene_into, template};
use monolayer::scene_file::{Override, keys::markdown, parse};
use monolayer::scenes::Scene;
use std::path::PathBuf;

/// The ring registered (once for the test process; the tests share it).
fn registered() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| monolayer::scenes::kind::register(&ring::RING).unwrap());
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("monolayer-ring-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The last row of `series.csv` in `out`, by column.
fn last_row(out: &std::path::Path) -> std::collections::HashMap<String, f64> {
    let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    header.iter().map(|h| h.to_string()).zip(last).collect()
}

#[test]
fn the_ring_runs_by_name_and_from_its_file_and_stretches_by_f_r_over_2k() {
    registered();
    let scene = builtin("ring").expect("the registered ring is a built-in name");
    assert!(matches!(scene, Scene::Custom(_)));
    assert!(all_scenes().iter().any(|s| s.0 == "ring"));
    let out = dir("name");
    let summary = run_scene_into(
        "ring",
        &scene,
        &out,
        &mut (),
        |_| {},
        &RunOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(summary.steps, 10);
    let row = last_row(&out);
    // 12 cells at radius 3, k = 1, F = 0.1: ε = 0.1 · 3 / 2 = 0.15
    assert_eq!(row["step"], 10.0);
    assert!((row["strain"] - 0.15).abs() < 1e-12, "{}", row["strain"]);
    assert!((row["exact_strain"] - 0.15).abs() < 1e-15);
    // the folder's scene.toml is the ring's file: run from it, the same series
    let text = std::fs::read_to_string(out.join("scene.toml")).unwrap();
    assert!(
        text.contains("[ring]") && text.contains("cells = 12"),
        "{text}"
    );
    let from_file = monolayer::scene_file::load(&out.join("scene.toml")).unwrap();
    assert_eq!(from_file, scene);
    let again = dir("file");
    run_scene_into(
        "ring",
        &from_file,
        &again,
        &mut (),
        |_| {},
        &RunOptions::default(),
    )
    .unwrap();
    let series = |d: &PathBuf| std::fs::read(d.join("series.csv")).unwrap();
    assert_eq!(series(&out), series(&again));
    for d in [out, again] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn the_strain_is_f_r_over_2k_whatever_the_cells() {
    registered();
    // 40 cells at radius 1.5, k = 2, F = 0.2 in 4 steps: ε = 0.2 · 1.5 / 4 = 0.075
    let set = |a: &str| Override::parse(a).unwrap();
    let sets = [
        "ring.cells=40",
        "ring.radius=1.5",
        "ring.k=2",
        "ring.force=0.2",
        "ring.steps=4",
    ];
    let scene = builtin_with("ring", &sets.map(set)).unwrap();
    let out = dir("forty");
    run_scene_into(
        "ring40",
        &scene,
        &out,
        &mut (),
        |_| {},
        &RunOptions::default(),
    )
    .unwrap();
    let row = last_row(&out);
    assert_eq!(row["step"], 4.0);
    assert!((row["strain"] - 0.075).abs() < 1e-12, "{}", row["strain"]);
    std::fs::remove_dir_all(out).unwrap();
}

#[test]
fn the_ring_is_in_template_and_keys_and_its_file_errors_name_key_and_line() {
    registered();
    let text = template("ring").unwrap().unwrap();
    assert!(
        text.contains("force = 0.1") && text.contains("[E/ℓ]"),
        "{text}"
    );
    assert_eq!(parse(&text, "ring.toml").unwrap(), builtin("ring").unwrap());
    let keys = markdown();
    assert!(keys.contains("## [ring]"), "{keys}");
    assert!(
        keys.contains("| `force` | float | finite | required | E/ℓ |"),
        "{keys}"
    );
    let file = "[ring]\ncells = 12\nforce = 0.1\nsteps = 10\n";
    let scene = parse(file, "r.toml").unwrap();
    let Scene::Custom(custom) = &scene else {
        panic!("{scene:?}")
    };
    // radius and k at their defaults
    assert_eq!(custom.0.nodes(), 13);
    assert!(
        format!("{scene:?}").contains("radius: 1.0, k: 1.0"),
        "{scene:?}"
    );
    let err = |text: &str| parse(text, "r.toml").unwrap_err();
    let e = err(&file.replace("cells = 12", "cells = 3"));
    assert_eq!((e.key(), e.line()), (Some("ring.cells"), Some(2)), "{e}");
    let e = err(&format!("{file}colour = 1\n"));
    assert_eq!((e.key(), e.line()), (Some("ring.colour"), Some(5)), "{e}");
    let e = err(&format!("{file}[newton]\nmax_iterations = 3\n"));
    assert_eq!(e.key(), Some("newton"), "{e}");
    let e = err(&file.replace("force = 0.1", "force = nan"));
    assert_eq!((e.key(), e.line()), (Some("ring.force"), Some(3)), "{e}");
    let e = err(&file.replace("steps = 10\n", ""));
    assert!(e.to_string().contains("missing key `steps`"), "{e}");
}

#[test]
fn a_ring_run_refuses_checkpoints_before_it_takes_its_folder() {
    registered();
    let scene = builtin("ring").unwrap();
    let out = dir("checkpoint");
    let options = RunOptions {
        checkpoint_every: Some(2),
        ..RunOptions::default()
    };
    let e = run_scene_into("ring", &scene, &out, &mut (), |_| {}, &options).unwrap_err();
    assert!(e.to_string().contains("write no checkpoints"), "{e}");
    assert!(!out.exists(), "the refused run made {}", out.display());
}
