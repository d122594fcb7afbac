//! `sensitivity`: a scene's forward parameter sensitivities as a CSV.

use super::SceneKeys;
use super::scenes::scene_of;
use std::path::PathBuf;

/// Runs `scene` with the sensitivities in `params` and writes the table.
pub(super) fn sensitivity(
    scene: &str,
    params: &str,
    out: Option<PathBuf>,
    cost: bool,
    keys: &SceneKeys,
) -> Result<(), Box<dyn std::error::Error>> {
    let (label, loaded) = scene_of(scene, keys)?;
    loaded.validate()?;
    let started = std::time::Instant::now();
    let table = monolayer::sensitivity::sensitivities(&loaded, params, &mut ())?;
    let seconds = started.elapsed().as_secs_f64();
    let out = out.unwrap_or_else(|| PathBuf::from(format!("sensitivities-{label}.csv")));
    table
        .write_csv(&out)
        .map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    say!(
        "scene '{label}': {} steps, {} parameter(s) × {} column(s) in {seconds:.3} s; wrote {}",
        table.rows.len(),
        table.keys.len(),
        table.columns.len(),
        out.display()
    );
    if cost {
        let plain = monolayer::sensitivity::plain_run_seconds(&loaded)?;
        say!(
            "the plain run: {plain:.3} s; with the sensitivities {:.2}× its time",
            seconds / plain
        );
    }
    if let Some(why) = &table.stopped {
        eprintln!("warning: derivatives not computed from there on: {why}");
    }
    Ok(())
}
