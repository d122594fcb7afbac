//! Checkpoint and restart (issue 17, item 5): a run killed at a random step
//! and resumed from its checkpoint is the uninterrupted run bit for bit —
//! series, collection, summary (its wall times aside), last frame — for
//! S5, S7 remodelled and S8; a finished run extended is the longer run; a
//! checkpoint of another version, a scene that cannot be checkpointed and
//! a folder without a checkpoint are refused with the cause.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn monolayer(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_monolayer"))
        .args(args)
        .output()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("resume-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The summary without its wall times.
fn summary(dir: &Path) -> serde_json::Value {
    let mut s: serde_json::Value =
        serde_json::from_slice(&read(&dir.join("summary.json"))).unwrap();
    let map = s.as_object_mut().unwrap();
    assert!(map.remove("seconds").is_some());
    for timing in [
        "solve_seconds",
        "remodel_seconds",
        "seconds_per_iteration",
        "seconds_per_remodelled_step",
        "remodel_stages",
        "peak_memory_bytes",
    ] {
        map.remove(timing);
    }
    s
}

/// `b` holds the outputs of `a`, bit for bit, and is complete.
fn same_outputs(a: &Path, b: &Path) {
    assert_eq!(read(&a.join("series.csv")), read(&b.join("series.csv")));
    assert_eq!(read(&a.join("frames.pvd")), read(&b.join("frames.pvd")));
    assert_eq!(summary(a), summary(b));
    let steps = summary(a)["steps"].as_u64().unwrap();
    let last = format!("frame_{steps:06}");
    let mut pieces = 0;
    for entry in std::fs::read_dir(a).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if name.starts_with(&last) {
            assert_eq!(read(&a.join(&name)), read(&b.join(&name)), "{name}");
            pieces += 1;
        }
    }
    assert!(pieces >= 2, "the last frame and its pieces");
    let manifest = String::from_utf8(read(&b.join("manifest.json"))).unwrap();
    assert!(manifest.contains("\"complete\""), "{manifest}");
    // no frame beyond the run's steps, none missing
    let frames = std::fs::read_dir(b)
        .unwrap()
        .filter(|e| {
            let n = e.as_ref().unwrap().file_name();
            let n = n.to_string_lossy();
            n.starts_with("frame_") && n.ends_with(".vtm")
        })
        .count();
    assert_eq!(frames as u64, steps);
}

/// The number of whole rows `series.csv` has (0 if none yet).
fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("series.csv"))
        .map(|t| t.matches('\n').count().saturating_sub(1))
        .unwrap_or(0)
}

/// Runs `scene` whole into `a`, then into `b` with checkpoints every 3
/// steps killed (SIGKILL) once `kill_at` rows are written, resumes `b`
/// and compares. Returns the step the checkpoint resumed from.
fn killed_and_resumed(scene: &str, kill_at: usize, a: &Path, b: &Path) -> usize {
    ok(&monolayer(&["run", scene, "--out", a.to_str().unwrap()]));
    let mut child = Command::new(env!("CARGO_BIN_EXE_monolayer"))
        .args(["run", scene, "--checkpoint-every", "3", "--out"])
        .arg(b)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() && rows(b) < kill_at {
        assert!(started.elapsed() < Duration::from_secs(120));
        std::thread::sleep(Duration::from_micros(200));
    }
    let killed = child.try_wait().unwrap().is_none();
    child.kill().ok();
    child.wait().unwrap();
    assert!(killed, "{scene} finished before row {kill_at}");
    assert!(
        !b.join("manifest.json").exists(),
        "a killed run has no manifest"
    );
    let out = monolayer(&["resume", b.to_str().unwrap()]);
    ok(&out);
    same_outputs(a, b);
    rows(b)
}

#[test]
fn a_killed_run_resumed_from_its_checkpoint_is_the_uninterrupted_run() {
    // random kill steps, seeded: S5 has 60 steps, S7 102, S8 241
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = |n: usize| {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        4 + (state >> 33) as usize % (n - 8)
    };
    for (scene, steps) in [("s5", 60), ("s7", 102), ("s8", 241)] {
        let kill_at = next(steps);
        let (a, b) = (
            scratch(&format!("{scene}-a")),
            scratch(&format!("{scene}-b")),
        );
        killed_and_resumed(scene, kill_at, &a, &b);
        let _ = (std::fs::remove_dir_all(&a), std::fs::remove_dir_all(&b));
    }
}

#[test]
fn a_finished_run_extended_is_the_longer_run() {
    let (a, b) = (scratch("extend-a"), scratch("extend-b"));
    // S7 fixed, 10 more healing steps
    ok(&monolayer(&[
        "run",
        "s7-fixed",
        "--set",
        "wound.heal_steps=50",
        "--out",
        a.to_str().unwrap(),
    ]));
    ok(&monolayer(&[
        "run",
        "s7-fixed",
        "--checkpoint-every",
        "51",
        "--out",
        b.to_str().unwrap(),
    ]));
    // a checkpoint of the end: resuming it as it is has nothing to do
    let out = monolayer(&["resume", b.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("nothing to continue"), "{err}");
    ok(&monolayer(&[
        "resume",
        b.to_str().unwrap(),
        "--extend",
        "10",
    ]));
    same_outputs(&a, &b);
    let _ = (std::fs::remove_dir_all(&a), std::fs::remove_dir_all(&b));
}

#[test]
fn what_cannot_be_resumed_says_why() {
    let dir = scratch("refused");
    let d = dir.to_str().unwrap();
    // no checkpoint
    ok(&monolayer(&["run", "s8", "--out", d]));
    let out = monolayer(&["resume", d]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("checkpoint.cbor") && err.contains("--checkpoint-every"),
        "{err}"
    );
    // a 3D aggregate cannot be checkpointed: refused before the folder is taken
    let aggregate = scratch("refused-aggregate");
    let out = monolayer(&[
        "run",
        "s2",
        "--checkpoint-every",
        "5",
        "--out",
        aggregate.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("3D aggregate"),
        "{err}"
    );
    assert!(!aggregate.exists());
    let out = monolayer(&["run", "s8", "--checkpoint-every", "0", "--out", d]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("≥ 1"));
    // a checkpoint of another program version
    ok(&monolayer(&[
        "run",
        "s8",
        "--checkpoint-every",
        "100",
        "--out",
        d,
    ]));
    let path = dir.join("checkpoint.cbor");
    let bytes = read(&path);
    let version = env!("CARGO_PKG_VERSION").as_bytes();
    let at = bytes
        .windows(version.len())
        .position(|w| w == version)
        .unwrap();
    let mut other = bytes.clone();
    other[at] = b'9';
    std::fs::write(&path, &other).unwrap();
    let out = monolayer(&["resume", d]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("written by monolayer 9") && err.contains("the version that wrote it"),
        "{err}"
    );
    // damaged
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let err = String::from_utf8_lossy(&monolayer(&["resume", d]).stderr).into_owned();
    assert!(err.contains("damaged"), "{err}");
    // --extend where there is no last phase to extend
    let s1 = scratch("refused-s1");
    ok(&monolayer(&[
        "run",
        "s1",
        "--checkpoint-every",
        "40",
        "--out",
        s1.to_str().unwrap(),
    ]));
    let out = monolayer(&["resume", s1.to_str().unwrap(), "--extend", "5"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--extend"), "{err}");
    let _ = (std::fs::remove_dir_all(&dir), std::fs::remove_dir_all(&s1));
}

/// Every file of a folder with its bytes.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut all: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                read(&e.path()),
            )
        })
        .collect();
    all.sort();
    all
}

#[test]
fn a_resume_never_shrinks_or_destroys_a_run() {
    let (dir, other, whole) = (
        scratch("keep"),
        scratch("keep-other"),
        scratch("keep-whole"),
    );
    let d = dir.to_str().unwrap();
    let tiny = |out: &Path, more: &[&str]| {
        let mut args = vec![
            "run",
            "s5",
            "--set",
            "geometry.grid=4",
            "--set",
            "loading.steps=4",
            "--checkpoint-every",
            "2",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(more);
        ok(&monolayer(&args));
    };
    // a complete run whose checkpoint is its last step: nothing to do,
    // nothing changed
    tiny(&dir, &[]);
    let before = files(&dir);
    let out = monolayer(&["resume", d]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("complete") && err.contains("nothing to continue"),
        "{err}"
    );
    assert_eq!(files(&dir), before);
    // --extend counts from the steps the folder has: 4 + 2 + 1
    ok(&monolayer(&["resume", d, "--extend", "2"]));
    assert_eq!(rows(&dir), 6);
    ok(&monolayer(&["resume", d, "--extend", "1"]));
    assert_eq!(rows(&dir), 7);
    tiny(&whole, &["--set", "loading.hold_steps=3"]);
    same_outputs(&whole, &dir);
    // and a plain resume does not cut it back
    let before = files(&dir);
    assert!(!monolayer(&["resume", d]).status.success());
    assert_eq!(files(&dir), before);
    // a checkpoint of another run, copied in: refused, nothing changed
    tiny(&other, &["--seed", "2"]);
    std::fs::copy(other.join("checkpoint.cbor"), dir.join("checkpoint.cbor")).unwrap();
    let before = files(&dir);
    let out = monolayer(&["resume", d, "--extend", "1"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("not of this folder's run"), "{err}");
    assert_eq!(files(&dir), before);
    for d in [dir, other, whole] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A damaged checkpoint never resumes into another run: of 200 single-bit
/// flips (seeded positions) of a real checkpoint, each is refused when
/// read or reads as the same checkpoint, and a handful, resumed through
/// the binary in a folder whose run was killed after it, are refused (no
/// `complete` manifest) or give the uninterrupted run bit for bit. A
/// truncated checkpoint is told in words.
#[test]
fn a_damaged_checkpoint_is_refused_or_resumes_to_the_same_run() {
    use monolayer::output::Checkpoint;
    let (whole, run) = (scratch("flip-whole"), scratch("flip-run"));
    let tiny = |out: &Path, more: &[&str]| {
        let mut args = vec![
            "run",
            "s5",
            "--set",
            "geometry.grid=4",
            "--set",
            "loading.steps=6",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(more);
        ok(&monolayer(&args));
    };
    tiny(&whole, &[]);
    tiny(&run, &["--checkpoint-every", "4"]);
    let path = run.join("checkpoint.cbor");
    let bytes = read(&path);
    let original = format!("{:?}", Checkpoint::read(&path).unwrap());
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut flips: Vec<usize> = (0..200)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 17) as usize % (8 * bytes.len())
        })
        .collect();
    let flipped = |bit: usize| {
        let mut b = bytes.clone();
        b[bit / 8] ^= 1 << (bit % 8);
        b
    };
    let scratch_file = scratch("flip-read");
    std::fs::create_dir_all(&scratch_file).unwrap();
    let one = scratch_file.join("checkpoint.cbor");
    let mut accepted = Vec::new();
    for &bit in &flips {
        std::fs::write(&one, flipped(bit)).unwrap();
        if let Ok(c) = Checkpoint::read(&one) {
            accepted.push(bit);
            assert_eq!(
                format!("{c:?}"),
                original,
                "bit {} of byte {} flipped: read as another checkpoint",
                bit % 8,
                bit / 8
            );
        }
    }
    eprintln!(
        "{} of {} flips read as the same checkpoint",
        accepted.len(),
        flips.len()
    );
    // end to end: a handful of them, and the last byte (the simulation's
    // state is at the end)
    flips.truncate(5);
    flips.push(8 * bytes.len() - 3);
    for (k, &bit) in flips.iter().enumerate() {
        let dir = scratch(&format!("flip-{k}"));
        std::fs::create_dir_all(&dir).unwrap();
        for entry in std::fs::read_dir(&run).unwrap() {
            let entry = entry.unwrap();
            std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
        }
        // killed after step 6: no manifest
        std::fs::remove_file(dir.join("manifest.json")).unwrap();
        std::fs::write(dir.join("checkpoint.cbor"), flipped(bit)).unwrap();
        let out = monolayer(&["resume", dir.to_str().unwrap()]);
        if out.status.success() {
            same_outputs(&whole, &dir);
        } else {
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(err.contains("checkpoint.cbor"), "{err}");
            let manifest = std::fs::read_to_string(dir.join("manifest.json")).unwrap_or_default();
            assert!(!manifest.contains("\"complete\""), "{manifest}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    // truncated: in words, naming the file
    std::fs::write(&one, &bytes[..bytes.len() / 3]).unwrap();
    let err = Checkpoint::read(&one).unwrap_err().to_string();
    assert!(
        err.contains("checkpoint.cbor") && err.contains("truncated") && !err.contains("Error {"),
        "{err}"
    );
    for d in [whole, run, scratch_file] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Issue 39, point 6: a run killed after its last checkpoint, at its last
/// step, before its pictures, summary and manifest: `resume` writes its
/// end — manifest, summary and pictures bitwise those of the whole run
/// (S5: a fixed topology of elastic laws, whose final frame the checkpoint
/// gives back exactly).
#[test]
fn a_run_killed_after_its_last_checkpoint_is_finished_by_resume() {
    let (a, b) = (scratch("end-a"), scratch("end-b"));
    let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
    ok(&monolayer(&[
        "run",
        "s5",
        "--checkpoint-every",
        "1",
        "--out",
        sa,
    ]));
    std::fs::create_dir_all(&b).unwrap();
    for entry in std::fs::read_dir(&a).unwrap() {
        let name = entry.unwrap().file_name();
        std::fs::copy(a.join(&name), b.join(&name)).unwrap();
    }
    let end = [
        "manifest.json",
        "summary.json",
        "reaction.png",
        "energies.png",
    ];
    for name in end.iter().chain(&["tissue_final.png"]) {
        std::fs::remove_file(b.join(name)).unwrap();
    }
    ok(&monolayer(&["resume", sb]));
    same_outputs(&a, &b);
    for name in [
        "manifest.json",
        "reaction.png",
        "energies.png",
        "tissue_final.png",
    ] {
        assert_eq!(read(&a.join(name)), read(&b.join(name)), "{name}");
    }
    // complete now: nothing more to continue
    let out = monolayer(&["resume", sb]);
    assert!(!out.status.success());
    let _ = (std::fs::remove_dir_all(&a), std::fs::remove_dir_all(&b));
}

/// Issue 39, point 7: a resume over frames deleted before the checkpoint's
/// step is refused, naming a missing file, the folder unchanged — never a
/// `complete` manifest with `frames.pvd` listing files that are not there.
#[test]
fn a_resume_over_deleted_frames_is_refused() {
    let dir = scratch("deleted-frames");
    let s = dir.to_str().unwrap();
    ok(&monolayer(&[
        "run",
        "s5",
        "--checkpoint-every",
        "20",
        "--out",
        s,
    ]));
    // the checkpoint is of step 60; a multiblock and a piece of another go
    std::fs::remove_file(dir.join("frame_000012.vtm")).unwrap();
    std::fs::remove_file(dir.join("frame_000030_cells.vtu")).unwrap();
    std::fs::remove_file(dir.join("manifest.json")).unwrap();
    let before = files(&dir);
    let out = monolayer(&["resume", s]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("2 file(s) of the frames up to the checkpoint's step 60 are missing (frame_000012.vtm, …)"),
        "{err}"
    );
    assert_eq!(files(&dir), before, "the folder is unchanged");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `resume` takes the picture flags of `run`: a step pictured at the
/// user's request in the extended part is drawn and listed.
#[test]
fn resume_takes_the_picture_flags() {
    let dir = scratch("pictures");
    let d = dir.to_str().unwrap();
    ok(&monolayer(&[
        "run",
        "s7-fixed",
        "--checkpoint-every",
        "51",
        "--out",
        d,
    ]));
    ok(&monolayer(&[
        "resume",
        d,
        "--extend",
        "4",
        "--picture-steps",
        "105",
        "--style",
        "paper",
    ]));
    assert!(dir.join("tissue_step_000105.png").exists());
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(summary.contains("tissue_step_000105.png"), "{summary}");
    // a bad flag is refused before the folder is touched
    let out = monolayer(&["resume", d, "--extend", "2", "--picture-steps", "500"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--picture-steps: step 500"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
