//! A run's folder never lies: re-runs leave no stale file, failures and
//! unfinished runs are told apart from complete ones, a folder in use or
//! holding other files is refused, and a run killed at any moment leaves
//! whole files.

use monolayer::output::{LOCK_FILE, MANIFEST_FILE, Manifest, RunDirError};
use monolayer::run::{RunError, RunOptions, builtin, run_scene_into, run_scene_with_hooks};
use monolayer::scenes::Scene;
use monolayer::scenes::stretch::Stretch;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("monolayer-rundir-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn manifest(dir: &Path) -> Manifest {
    let text = std::fs::read_to_string(dir.join(MANIFEST_FILE)).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn frames(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .unwrap()
        .filter(|e| {
            let n = e
                .as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .into_owned();
            n.starts_with("frame_") && n.ends_with(".vtm")
        })
        .count()
}

fn s5_steps(steps: usize) -> Scene {
    Scene::Stretch(Stretch {
        steps,
        ..Stretch::s5(1.0, 0.1, 5.0)
    })
}

#[test]
fn a_rerun_leaves_no_stale_file_and_a_failed_run_says_where() {
    let dir = scratch("rerun");
    run_scene_with_hooks("s5", &s5_steps(12), &dir, &mut (), |_| {}).unwrap();
    let m = manifest(&dir);
    assert_eq!(m.status, "complete");
    assert_eq!(frames(&dir), 12);
    assert!(m.files.contains(&"frame_000012.vtm".to_string()));
    assert!(
        m.files
            .contains(&"frame_000012_vertex_bars.vtu".to_string())
    );
    assert!(!dir.join(LOCK_FILE).exists(), "the lock is released");
    // a shorter re-run: exactly its own frames
    run_scene_with_hooks("s5", &s5_steps(4), &dir, &mut (), |_| {}).unwrap();
    assert_eq!(frames(&dir), 4);
    assert_eq!(manifest(&dir).status, "complete");
    // a run that fails: Newton allowed 2 iterations from the grips moved
    // alone (the predictor's start needs no more), no cutting
    let mut failing = Stretch::s5(1.0, 0.1, 5.0);
    failing.newton.max_iterations = 2;
    failing.max_cuts = 0;
    failing.predictor = false;
    let err = run_scene_with_hooks("failing", &Scene::Stretch(failing), &dir, &mut (), |_| {})
        .unwrap_err();
    let m = manifest(&dir);
    eprintln!("failed run: {err}; manifest {m:?}");
    assert_eq!(m.status, "failed");
    assert_eq!(m.failed_at_step, Some(1));
    assert!(
        m.cause.as_deref().unwrap().contains("did not converge"),
        "{m:?}"
    );
    assert_eq!(m.scene, "failing");
    assert_eq!(frames(&dir), 0, "no frame of the earlier run is left");
    assert!(
        !dir.join("summary.json").exists(),
        "no summary of the earlier run"
    );
    assert!(m.files.iter().all(|f| dir.join(f).is_file()));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_folder_in_use_or_holding_other_files_is_refused_before_step_1() {
    let dir = scratch("refused");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = s5_steps(2);
    // another live run holds it (its flock on the lock file)
    let holder = monolayer::output::RunDir::open(&dir, "s5", "", false).unwrap();
    let mut started = false;
    let err = run_scene_with_hooks("s5", &scene, &dir, &mut (), |_| started = true).unwrap_err();
    assert!(
        matches!(err, RunError::Dir(RunDirError::Locked { .. })),
        "{err}"
    );
    let pid = std::process::id();
    assert!(
        err.to_string()
            .contains(&format!("in use by another run (process {pid})")),
        "{err}"
    );
    assert!(!started);
    drop(holder);
    assert!(!dir.join(LOCK_FILE).exists(), "released");
    // a lock file naming a live process but locked by none (a run killed,
    // its pid reused) is free
    std::fs::write(dir.join(LOCK_FILE), format!("{pid}\n")).unwrap();
    run_scene_with_hooks("s5", &scene, &dir, &mut (), |_| {}).unwrap();
    // a lock left by a dead process is taken over
    std::fs::write(dir.join(LOCK_FILE), "4194304\n").unwrap();
    run_scene_with_hooks("s5", &scene, &dir, &mut (), |_| {}).unwrap();
    // a file no run wrote
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let err = run_scene_with_hooks("s5", &scene, &dir, &mut (), |_| started = true).unwrap_err();
    assert!(
        err.to_string().contains("notes.txt") && err.to_string().contains("--force"),
        "{err}"
    );
    assert!(!started);
    assert_eq!(frames(&dir), 2, "a refused run removes nothing");
    let force = RunOptions {
        force: true,
        ..RunOptions::default()
    };
    run_scene_into("s5", &scene, &dir, &mut (), |_| {}, &force).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("notes.txt")).unwrap(),
        "mine"
    );
    // a folder that cannot be made
    let blocked = dir.join("notes.txt").join("out");
    let err =
        run_scene_with_hooks("s5", &scene, &blocked, &mut (), |_| started = true).unwrap_err();
    assert!(!started, "{err}");
    assert!(err.to_string().contains("notes.txt"), "{err}");
    // a file named as the folder
    let err = run_scene_with_hooks("s5", &scene, &dir.join("notes.txt"), &mut (), |_| {
        started = true
    })
    .unwrap_err();
    assert!(!started, "{err}");
    assert!(err.to_string().contains("is a file, not a folder"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A `.vtu`, `.vtm` or `.pvd` is whole: it ends with its closing tag.
fn whole_xml(path: &Path) -> bool {
    std::fs::read_to_string(path).is_ok_and(|t| t.trim_end().ends_with("</VTKFile>"))
}

#[test]
fn a_run_killed_at_any_moment_leaves_whole_files() {
    let dir = scratch("killed");
    let run = || {
        Command::new(env!("CARGO_BIN_EXE_monolayer"))
            .args(["run", "s5", "--out"])
            .arg(&dir)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    // how long a whole run takes here (the faster of two)
    let mut whole = f64::INFINITY;
    for _ in 0..2 {
        let t = Instant::now();
        assert!(run().wait().unwrap().success());
        whole = whole.min(t.elapsed().as_secs_f64());
    }
    assert_eq!(manifest(&dir).status, "complete");
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let (mut kills, mut unfinished, mut tries) = (0, 0, 0);
    // until 20 runs were killed (a busy machine may let a run finish
    // before its kill; at most 80 tries)
    while kills < 20 && tries < 80 {
        tries += 1;
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        let delay = whole * 0.8 * ((state >> 11) as f64 / (1u64 << 53) as f64);
        let mut child = run();
        std::thread::sleep(Duration::from_secs_f64(delay));
        let killed = child.try_wait().unwrap().is_none();
        if killed {
            child.kill().unwrap();
            kills += 1;
        }
        let status = child.wait().unwrap();
        // the manifest: complete, or none (an unfinished run); a kill
        // after the manifest's last write, as the process exits, leaves a
        // complete folder and a killed status
        match std::fs::read_to_string(dir.join(MANIFEST_FILE)) {
            Ok(text) => {
                let m: Manifest = serde_json::from_str(&text).unwrap();
                assert_eq!(m.status, "complete");
                assert!(killed || status.success());
            }
            Err(_) => unfinished += 1,
        }
        // frames.pvd whole, every frame it lists whole
        let pvd = dir.join("frames.pvd");
        if pvd.exists() {
            assert!(whole_xml(&pvd), "frames.pvd is whole");
            let text = std::fs::read_to_string(&pvd).unwrap();
            for part in text.split("file=\"").skip(1) {
                let file = &part[..part.find('"').unwrap()];
                assert!(whole_xml(&dir.join(file)), "{file} is whole");
                // and every piece the multiblock names
                let vtm = std::fs::read_to_string(dir.join(file)).unwrap();
                for piece in vtm.split("file=\"").skip(1) {
                    let piece = &piece[..piece.find('"').unwrap()];
                    assert!(whole_xml(&dir.join(piece)), "{piece} is whole");
                }
            }
        }
        // series.csv: whole rows only
        if let Ok(text) = std::fs::read_to_string(dir.join("series.csv")) {
            assert!(text.is_empty() || text.ends_with('\n'), "no half row");
            let mut lines = text.lines();
            let width = lines.next().map_or(0, |h| h.split(',').count());
            assert!(lines.all(|l| l.split(',').count() == width));
        }
    }
    eprintln!(
        "{kills} kills in {tries} tries (a whole run: {whole:.2} s), {unfinished} folders left unfinished"
    );
    assert!(kills >= 20, "{kills} kills");
    // the folder of a killed run is taken over by the next run
    assert!(run().wait().unwrap().success());
    assert_eq!(manifest(&dir).status, "complete");
    assert!(builtin("s5").is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `monolayer ARGS --out DIR` started (stderr piped), returned once its
/// series holds `lines` lines (the header and `lines − 1` steps) or after
/// 20 s.
fn started_run(args: &[&str], dir: &Path, lines: usize) -> std::process::Child {
    let child = Command::new(env!("CARGO_BIN_EXE_monolayer"))
        .args(args)
        .arg("--out")
        .arg(dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(20)
        && std::fs::read_to_string(dir.join("series.csv")).map_or(0, |t| t.lines().count()) < lines
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

/// `kill -SIGNAL` a few steps into a run of s7-large: it finishes the step
/// in progress, says so, writes its folder as `interrupted` with every
/// completed step and releases it (exit code 130).
fn a_signal_finishes_the_step_and_says_interrupted(signal: &str) {
    let dir = scratch(&format!("sig{signal}"));
    // a few steps, then the signal
    let child = started_run(&["run", "s7-large"], &dir, 4);
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args([&format!("-{signal}"), &pid])
            .status()
            .unwrap()
            .success()
    );
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "SIG{signal}: {stderr}");
    assert!(stderr.contains("interrupted after step"), "{stderr}");
    let m = manifest(&dir);
    let step = m.interrupted_after_step.unwrap();
    eprintln!("SIG{signal}: interrupted after step {step}: {stderr}");
    assert_eq!(m.status, "interrupted");
    let rows = std::fs::read_to_string(dir.join("series.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(rows, step, "every completed step, nothing after");
    assert_eq!(frames(&dir), step);
    assert!(step < builtin("s7-large").unwrap().steps());
    assert!(!dir.join(LOCK_FILE).exists(), "the folder is released");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigint_finishes_the_step_and_says_interrupted() {
    a_signal_finishes_the_step_and_says_interrupted("INT");
}

/// SIGTERM (what Slurm and most schedulers send first) and SIGHUP (a
/// closed terminal) are Ctrl-C.
#[test]
fn sigterm_and_sighup_finish_the_step_as_sigint_does() {
    a_signal_finishes_the_step_and_says_interrupted("TERM");
    a_signal_finishes_the_step_and_says_interrupted("HUP");
}

/// A second SIGINT right after the first (GNU `timeout -s INT` signals
/// the process, then its group) is the same request: the run still
/// finishes its step and writes its folder.
#[test]
fn two_sigints_back_to_back_are_one_interruption() {
    let dir = scratch("sigint-twice");
    let args = [
        "run",
        "s5",
        "--set",
        "geometry.grid=20",
        "--set",
        "loading.steps=1000",
        "--frames-every",
        "1000",
    ];
    let child = started_run(&args, &dir, 3);
    let pid = child.id().to_string();
    for _ in 0..2 {
        let kill = Command::new("kill").args(["-INT", &pid]).status();
        assert!(kill.unwrap().success());
    }
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted after step"), "{stderr}");
    assert_eq!(manifest(&dir).status, "interrupted");
    assert!(!dir.join(LOCK_FILE).exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_time_limit_or_an_unwritable_output_stops_the_run_after_its_step() {
    let dir = scratch("limits");
    let limited = RunOptions {
        time_limit: Some(1e-9),
        ..RunOptions::default()
    };
    let err = run_scene_into("s5", &s5_steps(10), &dir, &mut (), |_| {}, &limited).unwrap_err();
    // honoured within step 1 (between its Newton iterations): no step done
    assert!(matches!(err, RunError::TimeLimit { step: 0, .. }), "{err}");
    let m = manifest(&dir);
    assert_eq!((m.status.as_str(), m.failed_at_step), ("failed", Some(0)));
    assert!(m.cause.unwrap().contains("time limit"));
    assert_eq!(frames(&dir), 0);
    // frame 3 cannot be written (a folder stands in its place): the run
    // stops after step 3 and says why
    std::fs::create_dir_all(dir.join("frame_000003_cells.vtu")).unwrap();
    let force = RunOptions {
        force: true,
        ..RunOptions::default()
    };
    let err = run_scene_into("s5", &s5_steps(10), &dir, &mut (), |_| {}, &force).unwrap_err();
    assert!(matches!(err, RunError::Output(_)), "{err}");
    assert!(err.to_string().contains("frame_000003_cells.vtu"), "{err}");
    let m = manifest(&dir);
    assert_eq!(
        (m.status.as_str(), m.failed_at_step),
        ("failed", Some(3)),
        "{m:?}"
    );
    let rows = std::fs::read_to_string(dir.join("series.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(rows <= 3, "{rows} rows");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn progress_is_printed_as_lines_when_stderr_is_not_a_terminal() {
    let dir = scratch("progress");
    let out = Command::new(env!("CARGO_BIN_EXE_monolayer"))
        .args(["run", "s5", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success());
    assert!(
        stderr.contains("s5: step 1/60") && stderr.contains("s5: step 60/60"),
        "{stderr}"
    );
    // each line says the step's Newton iterations and its residual: those
    // of the series' last row, a converged residual
    let last = stderr.lines().find(|l| l.contains("step 60/60")).unwrap();
    let series = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    let column = header
        .iter()
        .position(|&c| c == "newton_iterations")
        .unwrap();
    let iterations = series
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(column)
        .unwrap();
    assert!(
        last.contains(&format!(", {iterations} Newton iterations, ‖g‖ = ")),
        "{last}"
    );
    let residual: f64 = last
        .split("‖g‖ = ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(residual.is_finite() && residual < 1e-9, "{last}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run whose outputs would not fit the disk is refused before step 1,
/// naming the estimate; the free space is found for a folder still to be
/// made too.
#[test]
fn a_run_that_would_fill_the_disk_is_refused_before_step_one() {
    let dir = scratch("disk");
    let missing = dir.join("not").join("yet");
    let free = monolayer::run::disk_available(&missing).expect("the scratch file system");
    assert!(free > 0.0);
    let scene = s5_steps(10);
    let estimate = monolayer::run::disk_estimate(&scene, 1);
    assert!((10e6..20e6).contains(&estimate), "{estimate}");
    let tight = RunOptions {
        max_disk: Some(1e6),
        ..RunOptions::default()
    };
    let mut started = false;
    let err =
        run_scene_into("s5", &scene, &missing, &mut (), |_| started = true, &tight).unwrap_err();
    assert!(matches!(err, RunError::DiskFull { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("GB") && msg.contains("10 frames of 121 nodes"),
        "{msg}"
    );
    assert!(
        !started && !missing.exists(),
        "nothing ran, nothing written"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--frames-every N` writes a frame after every N-th step, the last and
/// the pictured ones only — and says so: `frames.pvd` and the manifest list
/// exactly the frames on disk, the series keeps every step, the disk
/// estimate counts the frames written; 0 is an error naming the option.
#[test]
fn frames_every_n_steps_writes_those_and_says_so() {
    let dir = scratch("frames-every");
    let thinned = RunOptions {
        frames_every: Some(5),
        ..RunOptions::default()
    };
    let summary = run_scene_into("s5", &s5_steps(12), &dir, &mut (), |_| {}, &thinned).unwrap();
    assert_eq!(summary.steps, 12);
    assert_eq!(frames(&dir), 3, "steps 5, 10 and the last");
    let pvd = std::fs::read_to_string(dir.join("frames.pvd")).unwrap();
    for step in [5, 10, 12] {
        let file = format!("frame_{step:06}.vtm");
        assert!(pvd.contains(&file) && dir.join(&file).exists(), "{file}");
        assert!(manifest(&dir).files.contains(&file), "{file}");
    }
    assert_eq!(pvd.matches("<DataSet").count(), 3);
    assert!(
        !manifest(&dir)
            .files
            .iter()
            .any(|f| f.starts_with("frame_000001"))
    );
    let series = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    assert_eq!(series.lines().count(), 13, "a header and every step");
    let scene = s5_steps(100);
    let estimate = |every| monolayer::run::disk_estimate(&scene, every);
    // frames: 100 every step, 10 + the last + 3 pictured every 10th, the
    // last and 3 pictured every 1000th (over the same other files)
    let ratio = (estimate(1) - estimate(1000)) / (estimate(10) - estimate(1000));
    approx::assert_relative_eq!(ratio, 96.0 / 10.0, max_relative = 1e-12);
    let never = RunOptions {
        frames_every: Some(0),
        ..RunOptions::default()
    };
    let err = run_scene_into(
        "s5",
        &s5_steps(3),
        &scratch("frames-0"),
        &mut (),
        |_| {},
        &never,
    )
    .unwrap_err();
    assert!(err.to_string().contains("--frames-every"), "{err}");
}

/// A step's `factorizations` are the numeric factorisations Newton
/// attempted: at least one per iteration in full Newton (an indefinite
/// tangent's shifted retries come on top), fewer than the iterations when
/// a factorisation is kept (modified Newton); the series writes them as
/// integers and the summary sums them.
#[test]
fn the_series_counts_each_steps_factorisations() {
    use monolayer::scenes::stretch::run_stretch;
    let full = Stretch {
        steps: 12,
        ..Stretch::s5(1.0, 0.1, 5.0)
    };
    let run = run_stretch(&full).unwrap();
    assert!(
        run.steps
            .iter()
            .all(|s| s.iterations > 0 && s.factorizations >= s.iterations),
        "{:?}",
        run.steps
            .iter()
            .map(|s| (s.iterations, s.factorizations))
            .collect::<Vec<_>>()
    );
    let mut modified = full.clone();
    modified.newton.keep_factorization = Some(0.5);
    modified.newton.keep_factorization_from = 0;
    let dir = scratch("factorisations");
    let summary = run_scene_into(
        "s5",
        &Scene::Stretch(modified),
        &dir,
        &mut (),
        |_| {},
        &RunOptions::default(),
    )
    .unwrap();
    let series = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    let column = |name: &str| -> Vec<usize> {
        let at = header.iter().position(|&c| c == name).unwrap();
        series
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(at).unwrap().parse().unwrap())
            .collect()
    };
    let (iterations, factorizations) = (column("newton_iterations"), column("factorizations"));
    assert_eq!(factorizations.iter().sum::<usize>(), summary.factorizations);
    assert_eq!(iterations.iter().sum::<usize>(), summary.newton_iterations);
    assert!(
        summary.factorizations < summary.newton_iterations && factorizations.iter().all(|&f| f > 0),
        "{factorizations:?} for {iterations:?}"
    );
}

/// A remodelled run's summary splits the remodel stage's time into its
/// parts (re-triangulation, map, new system), which sum to it, and gives
/// the process's peak memory; a run that does not remodel has no split.
#[test]
fn the_summary_splits_the_remodel_stages_time_and_gives_the_peak_memory() {
    let dir = scratch("remodel-stages");
    let summary = run_scene_with_hooks(
        "s5-remodel",
        &builtin("s5-remodel").unwrap(),
        &dir,
        &mut (),
        |_| {},
    )
    .unwrap();
    let stages = summary.stages;
    let parts = stages
        .remodel_stages
        .expect("a remodelled run has the split");
    for (what, seconds) in [
        ("re-triangulation", parts.remesh_seconds),
        ("map", parts.map_seconds),
        ("new system", parts.rebuild_seconds),
    ] {
        assert!(seconds > 0.0, "{what}: {seconds}");
    }
    let sum = parts.remesh_seconds + parts.map_seconds + parts.rebuild_seconds;
    assert!(
        (sum - stages.remodel_seconds).abs() <= 1e-9 * stages.remodel_seconds,
        "{sum} against {}",
        stages.remodel_seconds
    );
    let json = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(json.contains("\"map_seconds\""), "{json}");
    // and the process's peak memory, on a system that says it
    if cfg!(target_os = "linux") {
        let peak = summary.peak_memory_bytes.expect("VmHWM on Linux");
        assert!((1 << 20..1 << 40).contains(&peak), "{peak}");
        assert!(json.contains("\"peak_memory_bytes\""), "{json}");
    }
    let plain = scratch("remodel-stages-none");
    let summary = run_scene_with_hooks("s5", &s5_steps(3), &plain, &mut (), |_| {}).unwrap();
    assert_eq!(summary.stages.remodel_stages, None);
    let json = std::fs::read_to_string(plain.join("summary.json")).unwrap();
    assert!(!json.contains("remodel_stages"), "{json}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&plain);
}

/// A run removes only the files its previous run's manifest lists: a
/// folder of a user's files named like a run's outputs is refused, every
/// file intact; a file added to a run's folder afterwards is refused as
/// well (a run owns its folder: it does not share it without `--force`),
/// and `--force` runs there leaving the file alone.
#[test]
fn a_users_files_are_never_deleted_without_force() {
    let run = |dir: &Path, extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_monolayer"))
            .args(["run", "s5", "--set", "loading.steps=2", "--out"])
            .arg(dir)
            .args(extra)
            .output()
            .unwrap()
    };
    let users = scratch("users-files");
    std::fs::create_dir_all(&users).unwrap();
    let mine = ["holiday.png", "figure.svg", "series.csv", "summary.json"];
    for name in mine {
        std::fs::write(users.join(name), format!("the user's {name}")).unwrap();
    }
    let out = run(&users, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("holiday.png") && err.contains("--force"),
        "{err}"
    );
    for name in mine {
        let text = std::fs::read_to_string(users.join(name));
        assert_eq!(text.unwrap(), format!("the user's {name}"), "{name}");
    }
    assert_eq!(std::fs::read_dir(&users).unwrap().count(), mine.len());

    let dir = scratch("users-shot");
    assert!(run(&dir, &[]).status.success());
    std::fs::write(dir.join("shot.png"), "the user's picture").unwrap();
    let out = run(&dir, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("shot.png") && err.contains("--force"), "{err}");
    assert_eq!(
        manifest(&dir).status,
        "complete",
        "a refused run changes nothing"
    );
    let out = run(&dir, &["--force"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = manifest(&dir);
    assert!(!m.files.contains(&"shot.png".to_string()), "{m:?}");
    assert_eq!(
        std::fs::read_to_string(dir.join("shot.png")).unwrap(),
        "the user's picture"
    );
    // still not the run's: the next run refuses it again
    assert!(!run(&dir, &[]).status.success());
    let _ = (
        std::fs::remove_dir_all(&users),
        std::fs::remove_dir_all(&dir),
    );
}

/// Many runs starting at once in one folder, `rounds` times; with
/// `stale`, in a folder whose lock a killed run left: exactly one takes
/// it, every other is refused as the folder in use (never a raw error of
/// the lock file, never two holding it).
fn simultaneous_starts(stale: bool, rounds: usize) {
    use monolayer::output::RunDir;
    let threads = 12;
    for round in 0..rounds {
        let dir = scratch(&format!("race-{stale}-{round}"));
        if stale {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(dir.join(LOCK_FILE), "4194304\n").unwrap();
        }
        let barrier = std::sync::Barrier::new(threads);
        let results: Vec<Result<RunDir, RunDirError>> = std::thread::scope(|s| {
            let started: Vec<_> = (0..threads)
                .map(|_| {
                    s.spawn(|| {
                        barrier.wait();
                        RunDir::open(&dir, "s5", "", false)
                    })
                })
                .collect();
            started.into_iter().map(|t| t.join().unwrap()).collect()
        });
        let held = results.iter().filter(|r| r.is_ok()).count();
        for r in &results {
            if let Err(e) = r {
                assert!(
                    matches!(e, RunDirError::Locked { .. }),
                    "round {round}: {e}"
                );
                assert!(e.to_string().contains("in use"), "{e}");
            }
        }
        assert_eq!(held, 1, "round {round}: {held} runs hold the folder");
        drop(results);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn simultaneous_starts_in_a_new_folder_are_one_run_and_refusals_in_use() {
    simultaneous_starts(false, 20);
}

/// Issue 39, point 14: runs taking over a dead run's lock at once — the
/// lock an `flock` the kernel released with the dead process, so there is
/// nothing to take over by name: one holds the folder.
#[test]
fn simultaneous_starts_over_a_dead_runs_lock_are_one_run_and_refusals_in_use() {
    simultaneous_starts(true, 20);
}
