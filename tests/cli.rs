//! The `monolayer` command line as a user runs it.

use std::path::{Path, PathBuf};
use std::process::Command;

fn monolayer(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_monolayer"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// An empty folder of this test process's own, named `monolayer-TAG-PID`.
fn scratch(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("monolayer-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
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
    // a bound that is no bound, or no sample, is refused before any check
    for (flag, value, says) in [
        ("--exact-bound", "nan", "not a finite number > 0"),
        ("--fd-bound", "inf", "not a finite number > 0"),
        ("--exact-bound", "0", "not a finite number > 0"),
        ("--samples", "0", "0 is not in 1.."),
    ] {
        let out = monolayer(&["check-tangents", flag, value]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(says),
            "{flag} {value}: {err}"
        );
    }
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
        "frame_000102.vtm",
        "frame_000102_cells.vtu",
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
    let said = String::from_utf8_lossy(&ok.stdout);
    assert!(said.contains("ok — 60 steps"), "{said}");
    // the work a step may take, bounded and said: 50 iterations × the 127
    // solves of a step cut 6 deep
    assert!(
        said.contains("at most 6350 Newton iterations a step"),
        "{said}"
    );
    // halving the depth shrinks it: 50 × 7
    let shallow = monolayer(&[
        "validate",
        "examples/scenes/s5.toml",
        "--set",
        "loading.max_cuts=2",
    ]);
    let said = String::from_utf8_lossy(&shallow.stdout);
    assert!(
        said.contains("at most 350 Newton iterations a step"),
        "{said}"
    );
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

/// The last line of a failed command's stderr (its error).
fn error_line(out: &std::process::Output) -> String {
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    stderr.lines().last().unwrap_or("").to_string()
}

#[test]
fn validate_rejects_what_run_rejects_with_the_same_message() {
    let dir = std::env::temp_dir().join(format!("monolayer-dry-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let s5 = std::fs::read_to_string("examples/scenes/s5.toml").unwrap();
    let s7 = std::fs::read_to_string("examples/scenes/s7.toml").unwrap();
    let new_cases = [
        // a filter that peels every triangle away
        (
            "empty",
            s5.replace("tol_r = 0.54", "tol_r = 0.99"),
            "removed every triangle",
        ),
        // a wound never ablated
        (
            "never-ablated",
            s7.replace("ring_delay = 12", "ring_delay = 0")
                .replace("heal_steps = 40", "heal_steps = 0"),
            "ring_delay + heal_steps ≥ 1",
        ),
        // a count no run can make
        (
            "huge-steps",
            s5.replace("steps = 60", "steps = 100000000000"),
            "MAX_STEPS",
        ),
        // a grid the parser accepts but the machine cannot hold
        (
            "oversized",
            s5.replace("grid = 10", "grid = 1999"),
            "estimated to need",
        ),
    ];
    let mut files: Vec<(std::path::PathBuf, Option<&str>)> = Vec::new();
    for (name, text, expected) in &new_cases {
        assert_ne!(text, &s5, "{name}: the case edits the file");
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        files.push((path, Some(expected)));
    }
    let mut malformed: Vec<_> = std::fs::read_dir("tests/malformed")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    malformed.sort();
    assert!(malformed.len() >= 20);
    files.extend(malformed.into_iter().map(|p| (p, None)));
    for (path, expected) in &files {
        let file = path.to_str().unwrap();
        let validate = error_line(&monolayer(&["validate", file]));
        let out = dir.join("out");
        let run = error_line(&monolayer(&["run", file, "--out", out.to_str().unwrap()]));
        // the memory available is read at each call: it may move between
        // the two on a busy machine
        let steady = |line: &str| match line.find(" GB available") {
            Some(end) => {
                let start = line[..end].rfind(' ').map_or(0, |s| s + 1);
                format!("{}…{}", &line[..start], &line[end..])
            }
            None => line.to_string(),
        };
        assert_eq!(steady(&validate), steady(&run), "{file}");
        if let Some(e) = expected {
            assert!(validate.contains(e), "{file}: {validate}");
        }
    }
    // a valid scene: the sizes of the dry run
    let ok = monolayer(&["validate", "examples/scenes/s5.toml"]);
    let stdout = String::from_utf8_lossy(&ok.stdout);
    assert!(
        stdout.contains("121 nodes") && stdout.contains("nnz(L)"),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn templates_and_overrides_from_the_command_line() {
    // a template is a scene file: written out, it validates as the scene
    let template = monolayer(&["template", "s6"]);
    assert!(template.status.success());
    let path = std::env::temp_dir().join(format!("monolayer-template-{}.toml", std::process::id()));
    std::fs::write(&path, &template.stdout).unwrap();
    let file = monolayer(&["validate", path.to_str().unwrap()]);
    let builtin = monolayer(&["validate", "s6"]);
    // what the scene is, not what one iteration took (a wall time)
    let rest = |o: &std::process::Output| {
        let s = String::from_utf8_lossy(&o.stdout).into_owned();
        let from = s.find(": ok").unwrap_or(0);
        let to = s.find("one Newton iteration").unwrap_or(s.len());
        s[from..to.max(from)].to_string()
    };
    assert!(file.status.success() && builtin.status.success());
    assert_eq!(rest(&file), rest(&builtin));
    let _ = std::fs::remove_file(&path);

    // --set and --seed on validate and run; a bad override names itself
    let more = monolayer(&["validate", "s5", "--set", "loading.steps=7", "--seed", "3"]);
    let out = String::from_utf8_lossy(&more.stdout);
    assert!(
        more.status.success() && out.contains("ok — 7 steps"),
        "{out}"
    );
    let bad = monolayer(&["validate", "s5", "--set", "tissue.theta=2"]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success(), "{err}");
    assert!(
        err.contains("--set tissue.theta=2") && err.contains("in (0, 1]"),
        "{err}"
    );
    let bad = monolayer(&["validate", "s5", "--set", "theta"]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("expected table.key=value"));

    let dir = std::env::temp_dir().join(format!("monolayer-set-{}", std::process::id()));
    let run = |seed: &str| {
        let out = monolayer(&[
            "run",
            "s5",
            "--out",
            &dir.to_string_lossy(),
            "--set",
            "loading.steps=2",
            "--set",
            "loading.stretch=0.01",
            "--seed",
            seed,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read_to_string(dir.join("series.csv")).unwrap()
    };
    let a = run("1");
    // the folder's scene.toml is the scene run, overrides included: it
    // repeats the run to the last digit
    let again = dir.with_extension("again");
    let scene = dir.join("scene.toml");
    let out = monolayer(&[
        "run",
        &scene.to_string_lossy(),
        "--out",
        &again.to_string_lossy(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(again.join("series.csv")).unwrap(),
        a
    );
    let b = run("2");
    assert_eq!(a.lines().count(), 3, "{a}");
    assert_ne!(a, b, "the seed changes the tissue");
    let _ = std::fs::remove_dir_all(&dir);
    // a user's scene.toml in the folder is not the run's: refused, and
    // kept with --force
    std::fs::write(again.join("scene.toml"), "# mine\n").unwrap();
    let args = [
        "run",
        "s5",
        "--out",
        &again.to_string_lossy(),
        "--set",
        "loading.steps=1",
    ];
    let refused = monolayer(&args);
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("no monolayer run wrote (scene.toml)")
    );
    let forced = monolayer(&[&args[..], &["--force"]].concat());
    assert!(
        forced.status.success(),
        "{}",
        String::from_utf8_lossy(&forced.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(again.join("scene.toml")).unwrap(),
        "# mine\n"
    );
    let _ = std::fs::remove_dir_all(&again);

    // the key reference is the documentation
    let keys = monolayer(&["keys"]);
    assert!(String::from_utf8_lossy(&keys.stdout).contains("| `area_penalty` | float |"));
}

#[test]
fn a_sweep_runs_its_points_and_shards_collect_to_the_same_table() {
    let dir = std::env::temp_dir().join(format!("monolayer-sweep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("s.toml");
    std::fs::write(
        &file,
        "base = \"s5\"\n[keys]\n\"loading.steps\" = 2\n\"loading.stretch\" = [0.004, 0.008]\n\
         \"geometry.seed\" = { from = 1, to = 3 }\n",
    )
    .unwrap();
    let (whole, sharded) = (dir.join("whole"), dir.join("sharded"));
    let out = monolayer(&[
        "sweep",
        &file.to_string_lossy(),
        "--out",
        &whole.to_string_lossy(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = std::fs::read_to_string(whole.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = table.lines().collect();
    assert_eq!(rows.len(), 1 + 6, "{table}");
    assert!(
        rows[0].starts_with("point,geometry.seed,loading.steps,loading.stretch,status"),
        "{}",
        rows[0]
    );
    assert!(
        rows[1..].iter().all(|r| r.contains(",complete,2,")),
        "{table}"
    );
    // each point's factorisations: at least one per Newton iteration (full
    // Newton at 81 cells)
    let count = |row: &str, name: &str| -> usize {
        let at = rows[0].split(',').position(|c| c == name).unwrap();
        row.split(',').nth(at).unwrap().parse().unwrap()
    };
    assert!(
        rows[1..].iter().all(
            |r| count(r, "factorizations") >= count(r, "newton_iterations")
                && count(r, "newton_iterations") > 0
        ),
        "{table}"
    );
    // the reaction grows with the stretch: each seed's two points differ
    let column = rows[0]
        .split(',')
        .position(|c| c == "final_reaction")
        .unwrap();
    let reaction = |row: &str| row.split(',').nth(column).map(str::to_string);
    assert_ne!(reaction(rows[1]), reaction(rows[2]), "{table}");
    assert!(
        reaction(rows[1]).is_some_and(|r| r.parse::<f64>().is_ok()),
        "{table}"
    );
    assert!(whole.join("sweep.png").exists());
    assert!(
        whole
            .join("geometry.seed=2,loading.steps=2,loading.stretch=0.008/series.csv")
            .exists()
    );
    // three shards, then --collect: the same table; collecting early names
    // what is missing
    for k in 0..3 {
        let shard = format!("{k}/3");
        let out = monolayer(&[
            "sweep",
            &file.to_string_lossy(),
            "--out",
            &sharded.to_string_lossy(),
            "--shard",
            &shard,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        if k == 0 {
            let early = monolayer(&["sweep", "--collect", &sharded.to_string_lossy()]);
            let err = String::from_utf8_lossy(&early.stderr);
            assert!(
                !early.status.success() && err.contains("4 of 6 points not run yet"),
                "{err}"
            );
        }
    }
    let collected = monolayer(&["sweep", "--collect", &sharded.to_string_lossy()]);
    assert!(
        collected.status.success(),
        "{}",
        String::from_utf8_lossy(&collected.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(sharded.join("sweep.csv")).unwrap(),
        table
    );
    let bad = monolayer(&["sweep", &file.to_string_lossy(), "--shard", "3/3"]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("0 ≤ K < N"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `bench --table`, `bench --equilibrium` and `bench --hard` print one table: asked to
/// write a report file too, they refuse (naming the conflict) instead of
/// ignoring `--out`.
#[test]
fn a_single_bench_table_refuses_out() {
    let file = std::env::temp_dir().join(format!("monolayer-bench-{}.md", std::process::id()));
    for only in ["--table", "--equilibrium", "--hard"] {
        let out = monolayer(&["bench", only, "--quick", "--out", &file.to_string_lossy()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{only}: {stderr}");
        assert!(
            stderr.contains("cannot be used with") && stderr.contains("--out"),
            "{only}: {stderr}"
        );
        assert!(!file.exists());
    }
}

/// S2 ramped to no force (`force.total = 0`): the displacement figure's
/// abscissa, the force over the final force, is the ramp's fraction — not
/// 0/0, which failed the run after its last step.
#[test]
fn an_aggregate_ramped_to_no_force_completes() {
    let out = std::env::temp_dir().join(format!("monolayer-cli-s2-zero-{}", std::process::id()));
    let out_s = out.to_string_lossy().to_string();
    let mut args = vec!["run", "s2"];
    for set in [
        "geometry.grid=3",
        "geometry.grid_y=2",
        "geometry.grid_z=2",
        "force.steps=2",
        "force.total=0",
    ] {
        args.extend(["--set", set]);
    }
    args.extend(["--out", &out_s]);
    let run = monolayer(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(manifest.contains("complete"), "{manifest}");
    assert!(out.join("displacement.png").exists());
    let _ = std::fs::remove_dir_all(&out);
}

/// A sweep says what each point became: a point listed twice is refused
/// before any run, a point whose value is invalid fails with its error (in
/// sweep.csv, its folder's manifest and the exit code), `--jobs 0` is an
/// error.
#[test]
fn a_sweep_reports_every_point_truly() {
    let dir = scratch("sweep-truth");
    let (file, out) = (dir.join("s.toml"), dir.join("out"));
    let sweep = |grid: &str, jobs: &str| {
        std::fs::write(
            &file,
            format!("base = \"s5\"\n[keys]\n\"geometry.grid\" = {grid}\n\"loading.steps\" = [2]\n"),
        )
        .unwrap();
        monolayer(&[
            "sweep",
            &file.to_string_lossy(),
            "--out",
            &out.to_string_lossy(),
            "--jobs",
            jobs,
        ])
    };
    let twice = sweep("[3, 3]", "2");
    let err = String::from_utf8_lossy(&twice.stderr);
    assert!(
        !twice.status.success() && err.contains("points 0 and 1 are the same point"),
        "{err}"
    );
    assert!(!out.exists(), "refused before any run");
    let zero = sweep("[3, 4]", "0");
    assert!(!zero.status.success());
    assert!(String::from_utf8_lossy(&zero.stderr).contains("--jobs"));
    let invalid = sweep("[3, \"x\"]", "2");
    let err = String::from_utf8_lossy(&invalid.stderr);
    assert!(!invalid.status.success(), "{err}");
    assert!(err.contains("1 of 2 points failed"), "{err}");
    let table = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = table.lines().collect();
    assert!(rows[1].starts_with("0,3,2,complete,2,"), "{table}");
    assert!(rows[2].starts_with("1,x,2,failed,"), "{table}");
    let manifest =
        std::fs::read_to_string(out.join("geometry.grid=x,loading.steps=2/manifest.json")).unwrap();
    assert!(manifest.contains("expected a whole number"), "{manifest}");
    let collected = monolayer(&["sweep", "--collect", &out.to_string_lossy()]);
    let err = String::from_utf8_lossy(&collected.stderr);
    assert!(
        !collected.status.success() && err.contains("1 of 2 points did not complete"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every command writing to stdout ends quietly on a closed pipe (`| head
/// -0`: the reading end closed before anything is written), and a full
/// stdout is an error naming it, after a run whose folder is complete.
#[test]
fn a_closed_or_full_stdout_ends_every_command_cleanly() {
    let dir = scratch("stdout");
    let d = |name: &str| dir.join(name).to_string_lossy().into_owned();
    std::fs::write(
        dir.join("w.toml"),
        "base = \"s5\"\n[keys]\n\"geometry.grid\" = [3]\n\"loading.steps\" = [1]\n",
    )
    .unwrap();
    let tiny = ["--set", "geometry.grid=3", "--set", "loading.steps=1"];
    let (run, tangent, w) = (d("run"), d("k"), d("w.toml"));
    let (sweep, sweep_dir) = (d("sweep"), d("sweep"));
    let commands: Vec<Vec<&str>> = vec![
        [&["run", "s5", "--out", &run][..], &tiny].concat(),
        [&["validate", "s5"][..], &tiny].concat(),
        vec!["check-tangents", "--samples", "1"],
        vec!["export-tangent", "s5", "--step", "1", "--out", &tangent],
        vec!["run", "truss"],
        vec!["sweep", &w, "--out", &sweep],
        vec!["sweep", "--collect", &sweep_dir],
    ];
    for args in &commands {
        let mut child = Command::new(env!("CARGO_BIN_EXE_monolayer"))
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let output = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(output.status.success(), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_monolayer"))
        .args(&commands[0])
        .stdout(full)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot write to stdout"), "{stderr}");
    let manifest = std::fs::read_to_string(dir.join("run/manifest.json")).unwrap();
    assert!(manifest.contains("\"complete\""), "{manifest}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A file in the working directory named like a built-in scene does not
/// replace it: `s7` is the built-in scene, `./s7` the file.
#[test]
fn a_built_in_name_is_never_a_file_of_that_name() {
    let dir = scratch("shadow");
    let s5 = monolayer(&["template", "s5"]);
    std::fs::write(dir.join("s7"), &s5.stdout).unwrap();
    let validate = |arg: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_monolayer"))
            .args(["validate", arg])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    assert!(validate("s7").contains("wound healing"));
    assert!(validate("./s7").contains("stretch"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The truss (listed by `scenes`) refuses the flags it cannot honour,
/// naming each, and the commands that need a scene file say it has none.
#[test]
fn the_truss_refuses_what_it_cannot_do() {
    let out = std::env::temp_dir().join(format!("monolayer-truss-{}", std::process::id()));
    let o = out.to_string_lossy();
    for (flag, args) in [
        ("--out", vec!["--out", &*o]),
        ("--force", vec!["--force"]),
        ("--checkpoint-every", vec!["--checkpoint-every", "2"]),
        ("--frames-every", vec!["--frames-every", "2"]),
        ("--time-limit", vec!["--time-limit", "5"]),
        ("--max-memory", vec!["--max-memory", "5"]),
        ("--format", vec!["--format", "svg"]),
        ("--seed", vec!["--seed", "2"]),
    ] {
        let run = monolayer(&[&["run", "truss"][..], &args].concat());
        let err = error_line(&run);
        assert!(err.contains(flag) && err.contains("truss"), "{err}");
    }
    assert!(!out.exists());
    for args in [
        vec!["template", "truss"],
        vec!["validate", "truss"],
        vec!["export-tangent", "truss", "--step", "1", "--out", &*o],
    ] {
        let err = error_line(&monolayer(&args));
        assert!(err.contains("without a scene file"), "{args:?}: {err}");
    }
    assert!(!out.exists());
    assert!(monolayer(&["run", "truss"]).status.success());
}

/// `--seed` takes what a scene file's seed takes, its range in the
/// argument's error, and never silently beats `--set geometry.seed`.
#[test]
fn the_seed_flag_has_the_scenes_range_and_no_rival() {
    let err = String::from_utf8_lossy(
        &monolayer(&["validate", "s5", "--seed", "18446744073709551615"]).stderr,
    )
    .into_owned();
    assert!(
        err.contains("--seed") && err.contains("0..=9223372036854775807"),
        "{err}"
    );
    assert!(
        monolayer(&["validate", "s5", "--seed", "9223372036854775807"])
            .status
            .success()
    );
    let err = error_line(&monolayer(&[
        "validate",
        "s5",
        "--seed",
        "3",
        "--set",
        "geometry.seed=4",
    ]));
    assert!(err.contains("both set the seed"), "{err}");
}

/// `sweep --collect` reads only the points of one sweep: a point whose
/// folder holds the run of another scene (a shard rerun after the base
/// changed) is refused, named, and no table mixes the two.
#[test]
fn collect_refuses_the_points_of_another_sweep() {
    let dir = scratch("sweep-mixed");
    let (file, base, out) = (dir.join("w.toml"), dir.join("base.toml"), dir.join("out"));
    let template = monolayer(&["template", "s5"]);
    let s5 = String::from_utf8(template.stdout).unwrap();
    assert!(s5.contains("area_penalty = 5.0"), "{s5}");
    std::fs::write(
        &file,
        "base = \"base.toml\"\n[keys]\n\"geometry.grid\" = [3]\n\"loading.steps\" = [1]\n\
         \"geometry.seed\" = [1, 2, 3, 4]\n",
    )
    .unwrap();
    let sweep = |extra: &[&str]| {
        let mut args = vec![
            "sweep",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        monolayer(&args)
    };
    std::fs::write(&base, &s5).unwrap();
    let whole = sweep(&[]);
    assert!(
        whole.status.success(),
        "{}",
        String::from_utf8_lossy(&whole.stderr)
    );
    // another area penalty, and half the points run again
    std::fs::write(
        &base,
        s5.replace("area_penalty = 5.0", "area_penalty = 2.0"),
    )
    .unwrap();
    let shard = sweep(&["--shard", "0/2"]);
    assert!(
        shard.status.success(),
        "{}",
        String::from_utf8_lossy(&shard.stderr)
    );
    let collected = monolayer(&["sweep", "--collect", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&collected.stderr);
    assert!(!collected.status.success(), "{err}");
    assert!(
        err.contains("geometry.grid=3,geometry.seed=2,loading.steps=1")
            && err.contains("another sweep"),
        "{err}"
    );
    assert!(!err.contains("geometry.seed=1,"), "{err}");
    // run whole again: one sweep, collected
    assert!(sweep(&[]).status.success());
    let collected = monolayer(&["sweep", "--collect", out.to_str().unwrap()]);
    assert!(
        collected.status.success(),
        "{}",
        String::from_utf8_lossy(&collected.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Python check finds the release binary where cargo builds it: under
/// `CARGO_TARGET_DIR` when it is set (a shared build folder), under the
/// workspace's `target/` when not — never a `target/` assumed.
#[test]
fn the_python_check_finds_the_binary_through_cargo() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let script = root.join("tests/python/release-binary");
    let found = |target: Option<&Path>| {
        let mut command = Command::new(&script);
        command
            .env_remove("CARGO_TARGET_DIR")
            .current_dir(root.join("python"));
        if let Some(t) = target {
            command.env("CARGO_TARGET_DIR", t);
        }
        let out = command.output().expect("the script runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
    };
    let elsewhere = scratch("target-dir");
    assert_eq!(
        found(Some(&elsewhere)),
        elsewhere.join("release").join("monolayer")
    );
    // this test's own binary, where cargo put it (its target folder, set
    // or not)
    let target = |binary: &Path| {
        binary
            .parent()
            .and_then(Path::parent)
            .map(Path::to_path_buf)
    };
    let ours = target(Path::new(env!("CARGO_BIN_EXE_monolayer")));
    let theirs = match std::env::var_os("CARGO_TARGET_DIR") {
        Some(t) => found(Some(Path::new(&t))),
        None => found(None),
    };
    assert_eq!(target(&theirs), ours);
    for script in ["check", "read_frames.py"] {
        let text = std::fs::read_to_string(root.join("tests/python").join(script)).unwrap();
        assert!(!text.contains("target/release"), "{script} assumes target/");
        assert!(text.contains("release-binary"), "{script}");
    }
    let _ = std::fs::remove_dir_all(&elsewhere);
}

/// Issue 39, point 11: a run fails at the step whose remodelling leaves
/// no element, naming the step and the key to lower (the audit's `s4 --set
/// loading.stretch=1e20` ran 99 more steps of nothing, rc 0, `complete`).
/// No built-in scene empties any more (the re-triangulation refuses to
/// tear a tissue into more pieces), but a tissue held by its cells' areas
/// alone does: a 2 × 2 grid has one cell (its one interior node), and the
/// stretch re-triangulates it until that node is on the boundary — no
/// cell, no element, in one piece. With its events inside the step that
/// happens in step 2, once per step at the end of step 4; the series stops
/// before that step's row. The same tissue on a 1 × 1 grid has no cell to
/// start with: `validate` refuses it as the run does.
#[test]
fn a_run_fails_at_the_step_that_leaves_no_element() {
    let dir = scratch("emptied");
    let scene = dir.join("one-cell.toml");
    std::fs::write(
        &scene,
        "[geometry]\ngrid = 2\namplitude = 0.1\nseed = 1\n\n[tissue]\narea_penalty = 1.0\n\n\
         [loading]\nstretch = 3.0\nsteps = 60\n\n[remodel]\npolicy = \"refresh\"\nmap = \"none\"\n",
    )
    .unwrap();
    let scene = scene.to_str().unwrap();
    for (events, step) in [("in-step", 2), ("per-step", 4)] {
        let out_dir = dir.join(events);
        let set = format!("tissue.remodel_events={events}");
        let out = monolayer(&[
            "run",
            scene,
            "--set",
            &set,
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{events}: {stderr}");
        assert!(
            stderr.contains(&format!("step {step} left the tissue without any element"))
                && stderr.contains("lower loading.stretch (= 3.0)"),
            "{events}: {stderr}"
        );
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out_dir.join("manifest.json")).unwrap()).unwrap();
        assert_eq!(manifest["status"], "failed", "{events}");
        assert_eq!(manifest["failed_at_step"], step, "{events}");
        let cause = manifest["cause"].as_str().unwrap();
        assert!(cause.contains("lower loading.stretch (= 3.0)"), "{cause}");
        // the series stops before the emptied step's row
        let series = std::fs::read_to_string(out_dir.join("series.csv")).unwrap();
        let rows = series.lines().count() - 1;
        assert_eq!(rows, step - 1, "{events}: {series}");
    }
    // no cell at the start: the dry run refuses it with the run's words
    let empty = ["--set", "geometry.grid=1"];
    let out_dir = dir.join("start");
    let run = monolayer(
        &[
            &["run", scene][..],
            &empty,
            &["--out", out_dir.to_str().unwrap()],
        ]
        .concat(),
    );
    let validate = monolayer(&[&["validate", scene][..], &empty].concat());
    for out in [&run, &validate] {
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains("the scene's tissue has no element (at the start)")
                && stderr.contains("loading.stretch (= 3.0)"),
            "{stderr}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 39, point 17: a run with `--set` and no `--out` goes to
/// `out/<scene>-<first 8 hex of its scene hash>`, never over the plain
/// run's `out/<scene>`.
#[test]
fn an_override_run_without_out_gets_a_folder_of_its_own() {
    let cwd = scratch("override-out");
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_monolayer"))
            .args(args)
            .current_dir(&cwd)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let manifest = |dir: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap()
    };
    run(&["run", "s5", "--set", "loading.steps=30"]);
    let plain = cwd.join("out/s5");
    run(&["run", "s5", "--set", "loading.steps=30"]);
    run(&["run", "s5"]);
    let series = std::fs::read(plain.join("series.csv")).unwrap();
    run(&["run", "s5", "--set", "loading.steps=20"]);
    assert_eq!(std::fs::read(plain.join("series.csv")).unwrap(), series);
    let mut folders: Vec<String> = std::fs::read_dir(cwd.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    folders.sort();
    assert_eq!(folders.len(), 3, "{folders:?}");
    for name in folders.iter().filter(|n| *n != "s5") {
        let m = manifest(&cwd.join("out").join(name));
        let hash = m["scene_hash"].as_str().unwrap();
        assert_eq!(name, &format!("s5-{}", &hash[..8]));
        assert_eq!(m["status"], "complete");
    }
    let rows = |name: &str| {
        std::fs::read_to_string(cwd.join("out").join(name).join("series.csv"))
            .unwrap()
            .lines()
            .count()
            - 1
    };
    let mut steps: Vec<usize> = folders.iter().map(|n| rows(n)).collect();
    steps.sort();
    assert_eq!(steps, [20, 30, 60]);
    let _ = std::fs::remove_dir_all(&cwd);
}

/// Issue 39, point 20: `--help` does not call the program planar (S2 is a
/// 3D aggregate, S4 a surface).
#[test]
fn the_help_says_what_the_program_models() {
    let out = monolayer(&["--help"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("3D cell aggregates") && !text.contains("planar cell monolayers"),
        "{text}"
    );
}

/// Issue 39, point 10: the memory estimate counts the branches — each
/// extra `[[tissue.nodal]]` branch an element per bar. S5 with 2 000 extra
/// branches: `validate`'s estimate within 0.8–1.5× of the run's measured
/// peak (0.18 GB; it was estimated at 0.00 GB).
#[test]
fn the_memory_estimate_counts_the_branches() {
    let dir = scratch("branches");
    let template = monolayer(&["template", "s5"]);
    let mut text = String::from_utf8(template.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            if l.starts_with("steps = 60") {
                "steps = 2"
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    for _ in 0..2000 {
        text.push_str("\n[[tissue.nodal]]\nk = 0.0001\nlaw = \"elastic\"\n");
    }
    let file = dir.join("branches.toml");
    std::fs::write(&file, text).unwrap();
    let validated = monolayer(&["validate", file.to_str().unwrap()]);
    let said = String::from_utf8_lossy(&validated.stdout).into_owned()
        + &String::from_utf8_lossy(&validated.stderr);
    let estimate: f64 = said
        .split("estimated memory ")
        .nth(1)
        .and_then(|r| r.split(" GB").next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{said}"));
    let out = dir.join("out");
    let run = monolayer(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let Some(peak) = summary["peak_memory_bytes"].as_f64() else {
        return; // a system that does not say
    };
    let ratio = estimate * 1e9 / peak;
    assert!(
        (0.8..=1.5).contains(&ratio),
        "estimated {estimate} GB, measured {:.3} GB: ratio {ratio:.2}",
        peak / 1e9
    );
    let _ = std::fs::remove_dir_all(&dir);
}
