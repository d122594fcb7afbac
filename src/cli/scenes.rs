//! The subcommands about a scene without running it: `template`,
//! `validate` (a dry run), `export-tangent`, and the scene an argument
//! names (the truss has no scene file).

use super::SceneKeys;
use super::max_memory_bytes;
use super::print_quietly;
use monolayer::scenes::Scene;
use std::path::PathBuf;

/// The built-in example beyond the tissue scenes: `run truss` solves it
/// and prints the solution; it has no scene file.
pub(super) const TRUSS: &str = "truss";

/// Scenes of the command line beyond the tissue scenes.
pub(super) const EXTRA_SCENES: &[(&str, &str)] = &[(
    TRUSS,
    "a loaded Pratt truss (plain bar network), solved by Newton",
)];

/// The error of a command that needs a scene file, given the truss.
pub(super) fn no_truss(scene: &str) -> Result<(), Box<dyn std::error::Error>> {
    if scene == TRUSS {
        return Err(
            "'truss' is a built-in example without a scene file (`monolayer run truss` solves it and prints the solution); template, validate and export-tangent take the tissue scenes"
                .into(),
        );
    }
    Ok(())
}

pub(super) fn template(scene: &str) -> Result<(), Box<dyn std::error::Error>> {
    no_truss(scene)?;
    let text = monolayer::run::template(scene)
        .ok_or_else(|| monolayer::run::RunError::UnknownScene(scene.to_string()))??;
    print_quietly(&text)
}

/// The scene a command-line argument names ([`monolayer::run::scene_of`]),
/// with `keys` overridden.
pub(super) fn scene_of(
    arg: &str,
    keys: &SceneKeys,
) -> Result<(String, Scene), Box<dyn std::error::Error>> {
    no_truss(arg)?;
    monolayer::run::scene_of(arg, &keys.overrides()?)
        .map_err(|e| -> Box<dyn std::error::Error> { e })
}

pub(super) fn export_tangent(
    scene: &str,
    step: usize,
    out: PathBuf,
) -> Result<(), Box<dyn std::error::Error>> {
    use monolayer::export::ExportAt;
    let (label, scene) = scene_of(scene, &SceneKeys::default())?;
    if step == 0 || step > scene.steps() {
        return Err(format!(
            "scene '{label}' has steps 1 to {}: no step {step}",
            scene.steps()
        )
        .into());
    }
    let mut hook = ExportAt {
        step,
        dir: out,
        written: None,
    };
    scene.kind().run_with_hooks(&mut hook)?;
    let files = hook.written.ok_or("the scene ended before the step")??;
    say!(
        "scene '{label}', step {step}: wrote {}, {}, {}",
        files.tangent.display(),
        files.residual.display(),
        files.unknowns.display()
    );
    Ok(())
}

/// `validate`: a dry run — every check `run` makes before its first step,
/// with the same messages, and the sizes the run would work on.
pub(super) fn validate(
    file: &str,
    max_memory: Option<f64>,
    frames_every: Option<usize>,
    keys: &SceneKeys,
) -> Result<(), Box<dyn std::error::Error>> {
    let (_, scene) = scene_of(file, keys)?;
    let dry = monolayer::run::dry_run(&scene, max_memory_bytes(max_memory)?, frames_every)?;
    let (remodel, what) = (scene.kind().remodels(), scene.kind().describe());
    let step = if dry.probed_steps > 0 {
        format!(
            "{} steps solved here, {:.4} s a step and {:.4} s a frame",
            dry.probed_steps, dry.step_seconds, dry.frame_seconds
        )
    } else if dry.steps >= monolayer::run::PROBE_MIN_STEPS {
        format!(
            "its first steps not solved here (too slow or failed: {} iterations a step assumed)",
            monolayer::run::TYPICAL_STEP_ITERATIONS
        )
    } else {
        format!(
            "{} iterations a step (too few steps to solve some here)",
            monolayer::run::TYPICAL_STEP_ITERATIONS
        )
    };
    let remodelling = if remodel {
        format!(
            ", remodelling {:.2} s ({} events a step expected)",
            dry.remodel_seconds,
            monolayer::run::EVENTS_PER_STEP
        )
    } else {
        String::new()
    };
    say!(
        "{file}: ok — {} steps, {what}, remodelling {}; {} nodes, {} unknowns, nnz(K) {}, nnz(L) {}, estimated memory {:.2} GB, outputs {:.2} GB; one Newton iteration {:.2} ms here, {step}, so about {:.2} s (set-up {:.2} s, steps {:.2} s{remodelling}, the frames and pictures), at most {:.0} Newton iterations a step (its cuts included)",
        dry.steps,
        if remodel { "on" } else { "off" },
        dry.nodes,
        dry.unknowns,
        dry.tangent_nnz,
        dry.factor_nnz,
        dry.memory / 1e9,
        dry.disk / 1e9,
        dry.iteration_seconds * 1e3,
        dry.seconds,
        dry.setup_seconds,
        dry.steps as f64 * dry.step_seconds,
        dry.step_iterations
    );
    Ok(())
}
