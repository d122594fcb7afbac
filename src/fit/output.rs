//! A fit's files: `fit.csv` (the data against the fitted model at the
//! data's times), `fit_params.csv` (values, standard errors, correlations),
//! `fit.png` (the data against the fitted series) and the fitted scene
//! file when there is one.

use super::{FitError, FitResult};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes the fit's files into `dir` (created): `fit.csv`,
/// `fit_params.csv`, `fit.png` (titled `title`, the y-axis `column`) and,
/// given a scene file's text, `fitted.toml`. Returns the paths written.
pub fn write_outputs(
    result: &FitResult,
    dir: &Path,
    column: &str,
    title: &str,
    scene_file: Option<&str>,
) -> Result<Vec<PathBuf>, FitError> {
    let fail = |path: &Path, e: &dyn std::fmt::Display| {
        FitError::Output(format!("cannot write {}: {e}", path.display()))
    };
    std::fs::create_dir_all(dir).map_err(|e| fail(dir, &e))?;
    let mut written = Vec::new();
    let d = &result.data;
    let mut csv = String::from("time,data,sigma,model,residual\n");
    for i in 0..d.times.len() {
        let _ = writeln!(
            csv,
            "{:e},{:e},{:e},{:e},{:e}",
            d.times[i],
            d.values[i],
            d.sigmas[i],
            result.model[i],
            (result.model[i] - d.values[i]) / d.sigmas[i]
        );
    }
    let path = dir.join("fit.csv");
    std::fs::write(&path, csv).map_err(|e| fail(&path, &e))?;
    written.push(path);
    let mut head = vec!["key", "start", "value", "stderr"]
        .into_iter()
        .map(str::to_string)
        .collect::<Vec<_>>();
    head.extend(result.keys.iter().map(|k| format!("corr({k})")));
    let mut params = head.join(",") + "\n";
    for (i, k) in result.keys.iter().enumerate() {
        let mut row = vec![
            k.clone(),
            format!("{:e}", result.start[i]),
            format!("{:e}", result.values[i]),
            result
                .stderr
                .as_ref()
                .map_or("singular".into(), |s| format!("{:e}", s[i])),
        ];
        for j in 0..result.keys.len() {
            row.push(
                result
                    .correlation
                    .as_ref()
                    .map_or("singular".into(), |c| format!("{:.6}", c[i][j])),
            );
        }
        params += &(row.join(",") + "\n");
    }
    let path = dir.join("fit_params.csv");
    std::fs::write(&path, params).map_err(|e| fail(&path, &e))?;
    written.push(path);
    let data: Vec<(f64, f64)> = d
        .times
        .iter()
        .copied()
        .zip(d.values.iter().copied())
        .collect();
    let model: Vec<(f64, f64)> = result
        .curve
        .times
        .iter()
        .copied()
        .zip(result.curve.values.iter().copied())
        .collect();
    let path = dir.join("fit.png");
    crate::output::plot_series(
        &path,
        title,
        "time",
        column,
        &[("data", data), ("fit", model)],
        (1000, 700),
    )
    .map_err(|e| FitError::Output(e.to_string()))?;
    written.push(path);
    if let Some(text) = scene_file {
        let path = dir.join("fitted.toml");
        std::fs::write(&path, text).map_err(|e| fail(&path, &e))?;
        written.push(path);
    }
    Ok(written)
}
