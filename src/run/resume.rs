//! Continuing a run from its checkpoint, `extend` steps longer: which
//! scene a resume runs, and what it refuses.

use super::{RunError, RunOptions, RunSummary, StepProgress, preflight, run_in};
use crate::output::{self, Checkpoint, RunDir};
use crate::pipeline::SceneHooks;
use crate::scenes::Scene;
use std::path::Path;

/// Continues the run in folder `out` from its checkpoint
/// (`checkpoint.cbor`, written with [`RunOptions::checkpoint_every`]),
/// `extend` steps longer than the folder's scene (added to the last phase:
/// a stretch's hold, a wound's healing) — a failed, killed or finished
/// run. What cannot be resumed (`resumed_scene`) is refused before the
/// folder is touched. The folder is taken back ([`RunDir::resume`]): the
/// frames after the checkpoint's step go, the series and the collection
/// are rewritten from the checkpoint, and the steps after it run as the
/// uninterrupted run would have run them: its series, summary (wall times
/// aside) and frames are bitwise those of a run of the extended scene from
/// the start.
pub fn resume_run(
    out: &Path,
    extend: usize,
    hooks: &mut dyn SceneHooks,
    mut progress: impl FnMut(&StepProgress),
    options: &RunOptions,
) -> Result<RunSummary, RunError> {
    let checkpoint = Checkpoint::read(&out.join(output::CHECKPOINT_FILE))?;
    let scene = resumed_scene(out, &checkpoint, extend)?;
    let name = checkpoint.scene.clone();
    let template = preflight(&name, &scene, out, options)?;
    let missing = missing_frames(out, &checkpoint.frames);
    if let Some(first) = missing.first() {
        return Err(RunError::Resume(format!(
            "{}: {} file(s) of the frames up to the checkpoint's step {} are missing ({first}{}): a resume cannot write them again, and frames.pvd would list them; put them back, or run the scene again from the start (`monolayer run {} --out {} --force`; nothing was changed)",
            out.display(),
            missing.len(),
            checkpoint.step,
            if missing.len() > 1 { ", …" } else { "" },
            out.join(output::SCENE_FILE).display(),
            out.display(),
        )));
    }
    let dir = RunDir::resume(out, &name, &format!("{scene:?}"), checkpoint.step)?;
    run_in(
        &name,
        &scene,
        template,
        dir,
        hooks,
        &mut progress,
        options,
        Some(checkpoint),
    )
}

/// The files of the frames a checkpoint's collection lists (`frames`, up
/// to its step) missing from `out`: each multiblock, and each piece its
/// `file="…"` names, in order.
fn missing_frames(out: &Path, frames: &[(f64, String)]) -> Vec<String> {
    let mut missing = Vec::new();
    for (_, file) in frames {
        let Ok(text) = std::fs::read_to_string(out.join(file)) else {
            missing.push(file.clone());
            continue;
        };
        let pieces = text
            .split("file=\"")
            .skip(1)
            .filter_map(|rest| rest.split('"').next());
        missing.extend(
            pieces
                .filter(|piece| !out.join(piece).is_file())
                .map(str::to_string),
        );
    }
    missing
}

/// The steps of a scene's last phase, the ones `resume --extend` adds to
/// ([`crate::scenes::kind::SceneKind::last_phase`]).
fn last_phase(scene: &mut Scene) -> Option<&mut usize> {
    scene.last_phase()
}

/// The scene a resume of the run in `out` from `checkpoint` runs: the
/// folder's — its `scene.toml` (a run extended before is as long as it
/// became; the checkpoint's scene when the folder has none written by a
/// run) — `extend` steps longer. Refused, with the cause: a checkpoint of
/// another run (its scene differs from the folder's but for a shorter last
/// phase, or from the one the folder's manifest names), and a resume with
/// nothing to run (a complete run not extended, or no step after the
/// checkpoint's).
fn resumed_scene(out: &Path, checkpoint: &Checkpoint, extend: usize) -> Result<Scene, RunError> {
    let refuse = |why: String| Err(RunError::Resume(format!("{}: {why}", out.display())));
    let parse = |text: &str, what: &str| {
        crate::scene_file::parse(text, what).map_err(|e| RunError::Resume(format!("{what}: {e}")))
    };
    let saved = parse(&checkpoint.scene_file, "the checkpoint's scene")?;
    if output::run_dir::fnv1a(&format!("{saved:?}")) != checkpoint.scene_hash {
        return refuse(format!(
            "{}: its scene file does not read back as the scene it was written of (nothing was changed)",
            output::CHECKPOINT_FILE
        ));
    }
    let file = out.join(output::SCENE_FILE);
    let mut scene = if output::run_dir::written_scene_file(&file) {
        let text = std::fs::read_to_string(&file).map_err(|source| {
            RunError::Output(output::OutputError::Io {
                path: file.clone(),
                source,
            })
        })?;
        parse(&text, &file.display().to_string())?
    } else {
        saved.clone()
    };
    // the folder's scene is the checkpoint's, its last phase as long or
    // longer
    let mut expected = saved;
    if let (Some(theirs), Some(ours)) = (last_phase(&mut expected), last_phase(&mut scene)) {
        *theirs = (*theirs).max(*ours);
    }
    if format!("{expected:?}") != format!("{scene:?}") {
        return refuse(format!(
            "{} is not of this folder's run: its scene is not the one of {} (nothing was changed)",
            output::CHECKPOINT_FILE,
            output::SCENE_FILE
        ));
    }
    let manifest: Option<output::Manifest> =
        match std::fs::read_to_string(out.join(output::MANIFEST_FILE)) {
            Ok(text) => Some(serde_json::from_str(&text).map_err(|e| {
                RunError::Resume(format!(
                    "{}: {e}",
                    out.join(output::MANIFEST_FILE).display()
                ))
            })?),
            Err(_) => None,
        };
    if let Some(m) = &manifest {
        if m.scene_hash != output::run_dir::fnv1a(&format!("{scene:?}")) {
            return refuse(format!(
                "{} is not of this folder's run: its scene is not the one {} names (nothing was changed)",
                output::CHECKPOINT_FILE,
                output::MANIFEST_FILE
            ));
        }
        if m.status == "complete" && extend == 0 {
            return refuse(format!(
                "the run is complete ({} steps): nothing to continue (--extend N adds N steps)",
                scene.steps()
            ));
        }
    }
    match last_phase(&mut scene) {
        Some(steps) => *steps = steps.saturating_add(extend),
        None if extend > 0 => {
            return Err(RunError::Resume(
                "--extend: only a stretch (its hold) or a wound (its healing) can be extended"
                    .into(),
            ));
        }
        None => {}
    }
    // a checkpoint of the last step of a run not complete (killed after
    // it): the resume writes its end
    if checkpoint.step > scene.steps() {
        return refuse(format!(
            "the checkpoint is of step {}, the scene has {} steps: nothing to continue (--extend N adds N steps)",
            checkpoint.step,
            scene.steps()
        ));
    }
    Ok(scene)
}
