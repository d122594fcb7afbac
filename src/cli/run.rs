//! `run` and `resume`: the options they share, SIGINT, the progress
//! shown, and the report printed after a run.

use super::scenes::{TRUSS, scene_of};
use super::truss::truss;
use super::{SceneKeys, max_memory_bytes};
use std::path::PathBuf;

/// The options `run` and `resume` share.
pub(super) struct RunFlags {
    pub(super) time_limit: Option<f64>,
    pub(super) max_memory: Option<f64>,
    pub(super) format: Option<String>,
    pub(super) checkpoint_every: Option<usize>,
    pub(super) frames_every: Option<usize>,
    pub(super) pictures: PictureFlags,
}

/// What `run` draws its pictures as (`monolayer::run::PictureOptions`).
#[derive(clap::Args, Clone, Debug, Default)]
pub(super) struct PictureFlags {
    /// Also picture the tissue at these steps, comma-separated
    /// (`--picture-steps 1,50,100`): tissue_step_000050.png, … in the
    /// colour ranges the scene's own pictures share.
    #[arg(long, value_name = "STEPS", value_delimiter = ',')]
    picture_steps: Vec<usize>,
    /// Fix the colour bar of a quantity of the tissue pictures:
    /// area_change, tension (both bar networks), nodal_bars.tension or
    /// vertex_bars.tension (`--clim tension=-1:3`; repeatable). Default:
    /// the range of the pictured steps, ablated cells left out, symmetric
    /// about 0.
    #[arg(long, value_name = "QUANTITY=LO:HI")]
    clim: Vec<String>,
    /// The pictures' size: screen (1200 × 800 pixels, the default),
    /// paper (a one-column figure: 85 mm at 300 dpi, texts ≥ 7 pt) or
    /// paper-wide (two columns, 178 mm).
    #[arg(long, value_name = "STYLE")]
    style: Option<String>,
    /// The minutes one time unit T of the scene stands for: the series
    /// pictures' time axis in minutes, the conversion in its title.
    #[arg(long, value_name = "MINUTES")]
    minutes_per_unit: Option<f64>,
}

impl PictureFlags {
    /// The first of them given, if any.
    fn given(&self) -> Option<&'static str> {
        [
            ("--picture-steps", !self.picture_steps.is_empty()),
            ("--clim", !self.clim.is_empty()),
            ("--style", self.style.is_some()),
            ("--minutes-per-unit", self.minutes_per_unit.is_some()),
        ]
        .into_iter()
        .find_map(|(flag, given)| given.then_some(flag))
    }

    /// The options they give; an error naming the flag and the cause.
    fn options(&self) -> Result<monolayer::run::PictureOptions, String> {
        use monolayer::run::{ColourLimit, PictureStyle};
        let limits = self
            .clim
            .iter()
            .map(|text| ColourLimit::parse(text).map_err(|e| format!("--clim {e}")))
            .collect::<Result<_, _>>()?;
        let style = self
            .style
            .as_deref()
            .map(PictureStyle::parse)
            .transpose()
            .map_err(|e| format!("--style: {e}"))?
            .unwrap_or_default();
        if let Some(m) = self
            .minutes_per_unit
            .filter(|m| !(m.is_finite() && *m > 0.0))
        {
            return Err(format!(
                "--minutes-per-unit {m}: expected a number of minutes > 0"
            ));
        }
        Ok(monolayer::run::PictureOptions {
            steps: self.picture_steps.clone(),
            limits,
            style,
            minutes_per_unit: self.minutes_per_unit,
        })
    }
}

pub(super) fn run(
    scene: &str,
    out: Option<PathBuf>,
    force: bool,
    flags: &RunFlags,
    keys: &SceneKeys,
) -> Result<(), Box<dyn std::error::Error>> {
    if scene == TRUSS {
        let given = [
            ("--out", out.is_some()),
            ("--force", force),
            ("--time-limit", flags.time_limit.is_some()),
            ("--max-memory", flags.max_memory.is_some()),
            ("--format", flags.format.is_some()),
            ("--checkpoint-every", flags.checkpoint_every.is_some()),
            ("--frames-every", flags.frames_every.is_some()),
            (
                flags.pictures.given().unwrap_or("--picture-steps"),
                flags.pictures.given().is_some(),
            ),
            ("--set", !keys.set.is_empty()),
            ("--seed", keys.seed.is_some()),
        ];
        if let Some((flag, _)) = given.iter().find(|(_, given)| *given) {
            return Err(format!(
                "{flag} does not apply to the truss: a built-in example without a scene file, it prints its solution and writes no folder"
            )
            .into());
        }
        return truss();
    }
    let (label, loaded) = scene_of(scene, keys)?;
    let out = out.unwrap_or_else(|| default_out(&label, &loaded, keys));
    execute(&label, &out, force, flags, |progress, options| {
        monolayer::run::run_scene_into(&label, &loaded, &out, &mut (), progress, options)
    })
}

/// Where a run without `--out` goes: `out/<label>`; a run with overrides
/// (`--set`, `--seed`) to a folder of its own, never over the plain
/// run's: `out/<label>-<the first 8 hex digits of the scene's hash>` (its
/// manifest's `scene_hash`), one folder per distinct scene.
fn default_out(label: &str, scene: &monolayer::scenes::Scene, keys: &SceneKeys) -> PathBuf {
    let out = PathBuf::from("out");
    if keys.set.is_empty() && keys.seed.is_none() {
        return out.join(label);
    }
    let hash = monolayer::output::run_dir::fnv1a(&format!("{scene:?}"));
    out.join(format!("{label}-{}", &hash[..hash.len().min(8)]))
}

pub(super) fn resume(
    dir: &std::path::Path,
    extend: usize,
    flags: &RunFlags,
) -> Result<(), Box<dyn std::error::Error>> {
    let label = dir.file_name().map_or_else(
        || dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    execute(&label, dir, false, flags, |progress, options| {
        monolayer::run::resume_run(dir, extend, &mut (), progress, options)
    })
}

/// How long after a SIGINT another one is the same request, not a
/// second one (which ends the run at once).
const INTERRUPT_GRACE: std::time::Duration = std::time::Duration::from_secs(1);

/// Runs `go` with the flags' options, SIGINT (SIGTERM, SIGHUP) handled, progress shown.
fn execute(
    label: &str,
    out: &std::path::Path,
    force: bool,
    flags: &RunFlags,
    go: impl FnOnce(
        &mut dyn FnMut(&monolayer::run::StepProgress),
        &monolayer::run::RunOptions,
    ) -> Result<monolayer::run::RunSummary, monolayer::run::RunError>,
) -> Result<(), Box<dyn std::error::Error>> {
    use std::io::IsTerminal;
    if let Some(t) = flags.time_limit.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(format!("--time-limit {t}: expected a number of seconds > 0").into());
    }
    let max_memory = max_memory_bytes(flags.max_memory)?;
    let formats = monolayer::output::ImageFormats::parse(flags.format.as_deref().unwrap_or("png"))
        .map_err(|e| format!("--format: {e}"))?;
    let pictures = flags.pictures.options()?;
    // SIGINT, and as it SIGTERM (what schedulers send first) and SIGHUP
    // (ctrlc's `termination`): finish the step in progress, write a consistent folder; a
    // second one ends the process at once — unless it comes within
    // INTERRUPT_GRACE of the first, the same request (GNU `timeout -s INT`
    // signals the process, then its group)
    let interrupt = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = interrupt.clone();
    let mut first: Option<std::time::Instant> = None;
    ctrlc::set_handler(move || match first {
        None => {
            first = Some(std::time::Instant::now());
            flag.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        Some(t) if t.elapsed() < INTERRUPT_GRACE => {}
        Some(_) => std::process::exit(130),
    })?;
    // a progress bar on a terminal; plain lines, at most one a second,
    // when stderr is a file or a pipe
    let terminal = std::io::stderr().is_terminal();
    let bar = indicatif::ProgressBar::new(0);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] step {pos}/{len} ({elapsed})")
    {
        bar.set_style(style);
    }
    bar.set_message(label.to_string());
    let started = std::time::Instant::now();
    let mut last_line: Option<std::time::Instant> = None;
    let mut progress = |p: &monolayer::run::StepProgress| {
        let (k, n) = (p.step, p.total);
        let newton = format!(
            "{} Newton iterations, ‖g‖ = {:.1e}",
            p.iterations, p.residual
        );
        if terminal {
            bar.set_length(n as u64);
            bar.set_position(k as u64);
            bar.set_message(format!("{label} ({newton})"));
        } else if last_line.is_none_or(|t| t.elapsed().as_secs_f64() >= 1.0) || k == n {
            eprintln!(
                "{label}: step {k}/{n}, {newton} ({:.1} s)",
                started.elapsed().as_secs_f64()
            );
            last_line = Some(std::time::Instant::now());
        }
    };
    let options = monolayer::run::RunOptions {
        force,
        time_limit: flags.time_limit,
        interrupt: Some(interrupt),
        max_memory,
        formats,
        max_disk: None,
        checkpoint_every: flags.checkpoint_every,
        frames_every: flags.frames_every,
        pictures,
    };
    let summary = go(&mut progress, &options);
    bar.finish_and_clear();
    let summary = summary?;
    report(&summary.scene, &summary, out)
}

fn report(
    scene: &str,
    summary: &monolayer::run::RunSummary,
    out: &std::path::Path,
) -> Result<(), Box<dyn std::error::Error>> {
    say!(
        "scene '{scene}': {} steps, {} Newton iterations ({} factorisations), {} remodelling events, {}",
        summary.steps,
        summary.newton_iterations,
        summary.factorizations,
        summary.remodelling_events,
        match (summary.final_wound_ratio, summary.final_reaction) {
            (Some(r), _) => format!("final wound-area ratio r_A = {:.2} %", 100.0 * r),
            (None, Some(r)) => format!("final reaction {r:.6}"),
            // a kind of its own: its numbers are its series' columns
            (None, None) => "its values in series.csv".into(),
        }
    );
    say!(
        "wall time {:.3} s (solving {:.3} s{}; remodelling {:.3} s{}{}){}; wrote {} in {}",
        summary.seconds,
        summary.stages.solve_seconds,
        per("Newton iteration", summary.stages.seconds_per_iteration),
        summary.stages.remodel_seconds,
        per(
            "remodelled step",
            summary.stages.seconds_per_remodelled_step
        ),
        summary
            .stages
            .remodel_stages
            .map_or_else(String::new, |r| format!(
                ": re-triangulation {:.3} s, map {:.3} s, new system {:.3} s",
                r.remesh_seconds, r.map_seconds, r.rebuild_seconds
            )),
        summary
            .peak_memory_bytes
            .map_or_else(String::new, |b| format!(
                ", peak memory {:.2} GB",
                b as f64 / 1e9
            )),
        summary.files.join(", "),
        out.display()
    );
    if let Some(inv) = &summary.inversions {
        eprintln!(
            "warning: {} of {} steps left the tissue inverted (first at step {}; at most {} nodal triangles inverted and {} cells with area ≤ 0 at a step; {} and {} at the end): see inverted_triangles and nonpositive_cells in series.csv; tissue.fail_on_inversion = true makes it an error",
            inv.steps,
            summary.steps,
            inv.first_step,
            inv.max_inverted_triangles,
            inv.max_nonpositive_cells,
            inv.final_inverted_triangles,
            inv.final_nonpositive_cells,
        );
    }
    Ok(())
}

/// ", `seconds` s per `what`", or nothing when there was none.
fn per(what: &str, seconds: Option<f64>) -> String {
    seconds.map_or_else(String::new, |s| {
        if s < 0.1 {
            format!(", {:.3} ms per {what}", 1e3 * s)
        } else {
            format!(", {s:.3} s per {what}")
        }
    })
}
