//! Time limits and interrupts are honoured within a step — between its
//! Newton iterations and before each sub-step of a cut step — not only
//! after it: a run stops at its limit however long its steps, its folder
//! holds the completed steps, its manifest says why, and a run with
//! checkpoints is resumed to the uninterrupted run bit for bit.

use monolayer::aggregate::Aggregate;
use monolayer::output::{MANIFEST_FILE, Manifest, SERIES_FILE};
use monolayer::pipeline::Hooks;
use monolayer::run::{RunError, RunOptions, resume_run, run_scene_into};
use monolayer::scenes::Scene;
use monolayer::scenes::stretch::Stretch;
use monolayer::tissue::Tissue;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("monolayer-limits-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn manifest(dir: &Path) -> Manifest {
    let text = std::fs::read_to_string(dir.join(MANIFEST_FILE)).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn series_rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join(SERIES_FILE))
        .map_or(0, |t| t.lines().count().saturating_sub(1))
}

fn s5_steps(steps: usize) -> Scene {
    Scene::Stretch(Stretch {
        steps,
        ..Stretch::s5(1.0, 0.1, 5.0)
    })
}

/// What a hook does the first time step `at` asks whether to stop (between
/// its first and second Newton iterations).
#[derive(Clone)]
enum Within {
    /// Sets the run's interrupt flag (as SIGINT does).
    Interrupt(Arc<AtomicBool>),
    /// Sleeps this long: the step outlasts the time limit.
    Sleep(Duration),
}

struct InStep {
    at: usize,
    what: Within,
    asked: usize,
}

impl Hooks<Tissue> for InStep {
    fn cancelled(&mut self, step: usize) -> bool {
        if step == self.at {
            self.asked += 1;
            if self.asked == 1 {
                match &self.what {
                    Within::Interrupt(flag) => flag.store(true, Ordering::Relaxed),
                    Within::Sleep(d) => std::thread::sleep(*d),
                }
            }
        }
        false
    }
}
impl Hooks<Tissue<3>> for InStep {}
impl Hooks<Aggregate> for InStep {}

#[test]
fn an_interrupt_within_a_step_ends_the_run_after_the_step_before() {
    let dir = scratch("interrupt");
    let flag = Arc::new(AtomicBool::new(false));
    let options = RunOptions {
        interrupt: Some(flag.clone()),
        ..RunOptions::default()
    };
    let mut hooks = InStep {
        at: 4,
        what: Within::Interrupt(flag),
        asked: 0,
    };
    let err = run_scene_into("s5", &s5_steps(10), &dir, &mut hooks, |_| {}, &options).unwrap_err();
    // step 4 was asked once: abandoned at its second Newton iteration
    assert_eq!(hooks.asked, 1);
    assert!(matches!(err, RunError::Interrupted { step: 3 }), "{err}");
    let m = manifest(&dir);
    assert_eq!(m.status, "interrupted");
    assert_eq!(m.interrupted_after_step, Some(3));
    assert_eq!(series_rows(&dir), 3);
    assert!(dir.join("summary.json").exists() && dir.join("reaction.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_time_limit_within_a_step_stops_there_and_the_run_resumes_bitwise() {
    let (full, dir) = (scratch("full"), scratch("limited"));
    let options = RunOptions {
        checkpoint_every: Some(1),
        ..RunOptions::default()
    };
    run_scene_into("s5", &s5_steps(8), &full, &mut (), |_| {}, &options).unwrap();
    // step 5 outlasts the limit between its Newton iterations
    let limited = RunOptions {
        time_limit: Some(1.0),
        ..options.clone()
    };
    let mut hooks = InStep {
        at: 5,
        what: Within::Sleep(Duration::from_millis(1100)),
        asked: 0,
    };
    let started = Instant::now();
    let err = run_scene_into("s5", &s5_steps(8), &dir, &mut hooks, |_| {}, &limited).unwrap_err();
    assert!(started.elapsed() < Duration::from_secs(5));
    // asked once: the limit passed in that ask is honoured there
    assert_eq!(hooks.asked, 1);
    assert!(matches!(err, RunError::TimeLimit { step: 4, .. }), "{err}");
    let m = manifest(&dir);
    assert_eq!((m.status.as_str(), m.failed_at_step), ("failed", Some(4)));
    let cause = m.cause.unwrap();
    assert!(
        cause.contains("time limit of 1 s reached after step 4")
            && cause.contains("continues it from the checkpoint of step 4"),
        "{cause}"
    );
    assert_eq!(series_rows(&dir), 4);
    // resumable: the rest of the run is the uninterrupted one's, bit for bit
    resume_run(&dir, 0, &mut (), |_| {}, &options).unwrap();
    assert_eq!(manifest(&dir).status, "complete");
    let series = |d: &Path| std::fs::read(d.join(SERIES_FILE)).unwrap();
    assert_eq!(series(&dir), series(&full));
    for d in [full, dir] {
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// The audit's case: one Newton iteration a step and 30 cuts (up to 2³⁰
/// sub-steps in a step) ran past 60 s under `--time-limit 5`. Through the
/// binary: the process ends within max(5 %, 0.2 s) of its limit, rc 1,
/// its manifest saying it stopped at the limit.
#[test]
fn a_time_limit_stops_an_endless_step_within_its_tolerance() {
    let dir = scratch("endless");
    let limit = 2.0;
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_monolayer"))
        .args(["run", "s5", "--set", "newton.max_iterations=1"])
        .args(["--set", "loading.max_cuts=30", "--time-limit", "2", "--out"])
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // a run that ignores its limit is killed at 10 s, the test failed
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(10) {
            let _ = child.kill();
            panic!("still running 10 s into a 2 s limit");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let seconds = started.elapsed().as_secs_f64();
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    let tolerance = f64::max(0.05 * limit, 0.2);
    assert!(
        seconds >= limit && seconds <= limit + tolerance,
        "stopped after {seconds:.3} s, limit {limit} s ± {tolerance} s"
    );
    assert!(stderr.contains("time limit of 2 s reached"), "{stderr}");
    let m = manifest(&dir);
    assert_eq!(m.status, "failed");
    assert!(m.cause.unwrap().contains("time limit of 2 s reached"));
    let _ = std::fs::remove_dir_all(&dir);
}
