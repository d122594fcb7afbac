//! `fit`: a scene's parameters fitted to a measured series by
//! Levenberg–Marquardt with the exact sensitivities (docs/SENSITIVITY.md
//! "Fitting"); `s8-bar` stands for S8's single element.

use super::SceneKeys;
use super::scenes::scene_of;
use monolayer::fit::{self, Data, FitResult, HeldBar, S8_BAR_KEYS, SceneForward};
use std::path::{Path, PathBuf};

/// The name of S8's single element, a model without a scene file.
pub(super) const S8_BAR: &str = "s8-bar";

/// Fits `params` of `scene` to the `column` series of the file `data`.
pub(super) fn fit(
    scene: &str,
    data: &Path,
    column: &str,
    params: &str,
    out: Option<PathBuf>,
    keys: &SceneKeys,
) -> Result<(), Box<dyn std::error::Error>> {
    let data = Data::load(data)?;
    let params = fit::parse_params(params)?;
    let (label, result, scene_file) = if scene == S8_BAR {
        if !keys.set.is_empty() || keys.seed.is_some() {
            return Err(format!(
                "`{S8_BAR}` (S8's single element) has no scene keys to --set: its parameters \
                 are {}",
                S8_BAR_KEYS.join(", ")
            )
            .into());
        }
        if column != "stress" {
            return Err(format!(
                "`{column}` is not a column of `{S8_BAR}`: its one column is `stress`"
            )
            .into());
        }
        let mut bar = HeldBar::s8();
        (
            S8_BAR.to_string(),
            fit::fit(&mut bar, &params, &data)?,
            None,
        )
    } else {
        let (label, loaded) = scene_of(scene, keys)?;
        loaded.validate()?;
        let mut forward = SceneForward::new(&loaded, column)?;
        let result = fit::fit(&mut forward, &params, &data)?;
        let header = format!(
            "scene '{label}' with {} fitted by `monolayer fit` to {} points of `{column}`",
            result.keys.join(", "),
            data.times.len()
        );
        let text = forward.scene_file(&result.keys, &result.values, &header)?;
        (label, result, Some(text))
    };
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(format!("fit-{label}")));
    let title = format!("{label}: {column}, data and fit");
    let written = fit::write_outputs(&result, &out, column, &title, scene_file.as_deref())?;
    report(&label, &result)?;
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    say!("wrote {}", names.join(", "));
    for w in &result.warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}

fn report(label: &str, r: &FitResult) -> Result<(), Box<dyn std::error::Error>> {
    say!(
        "scene '{label}': {} iterations ({} runs), {}; Σr² = {:.6e}, s² = {:.6e}",
        r.iterations,
        r.evaluations,
        r.termination,
        r.rss,
        r.s2
    );
    say!("| key | start | fitted | standard error |");
    say!("|---|---|---|---|");
    for (i, k) in r.keys.iter().enumerate() {
        let se = r
            .stderr
            .as_ref()
            .map_or("— (JᵀJ singular)".to_string(), |s| {
                format!("{:.6e}", s[i])
            });
        say!(
            "| `{k}` | {:.6e} | {:.6e} | {se} |",
            r.start[i],
            r.values[i]
        );
    }
    if let Some(c) = r.correlation.as_ref().filter(|_| r.keys.len() > 1) {
        say!("correlations:");
        for (i, row) in c.iter().enumerate() {
            let cells: Vec<String> = row.iter().map(|x| format!("{x:+.4}")).collect();
            say!("  {:28} {}", r.keys[i], cells.join(" "));
        }
    }
    say!(
        "identifiable: {} (largest |correlation| {:.6}, relative singular values {:.3e} … {:.3e})",
        if r.identifiable() { "yes" } else { "no" },
        r.max_correlation,
        r.singular_values.first().copied().unwrap_or(0.0),
        r.singular_values.last().copied().unwrap_or(0.0)
    );
    Ok(())
}
