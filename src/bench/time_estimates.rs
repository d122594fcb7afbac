//! `monolayer bench --estimates`: `validate`'s time estimate against the
//! measured run (issue #39, point 16), in one process — for S5, S7,
//! S7-large and S5 at 10⁴ cells, the dry run ([`monolayer::run::dry_run`])
//! and then the run itself into a scratch folder (frames, pictures and
//! all, as `monolayer run` writes them), one after the other. The table
//! shows the estimate's pieces next to what the run measured, so that a
//! ratio off by more than 2× says which piece is wrong.

use super::{Table, machine};
use monolayer::run::{DryRun, RunOptions, RunSummary, builtin_with, dry_run, run_scene_into};
use monolayer::scene_file::Override;
use std::fmt::Write as _;
use std::time::Instant;

/// The cases: the label, the built-in scene, its `--set` overrides.
const CASES: [(&str, &str, &[&str]); 4] = [
    ("s5", "s5", &[]),
    ("s7", "s7", &[]),
    ("s7-large", "s7-large", &[]),
    ("S5 at 10⁴ cells", "s5", &["geometry.grid=100"]),
];

/// One case measured: the dry run, the run's summary and its wall time.
struct Measured {
    dry: DryRun,
    run: RunSummary,
    seconds: f64,
}

/// Dry run, then run, of the built-in scene `name` with `sets`.
fn measure(name: &str, sets: &[&str]) -> Result<Measured, String> {
    let overrides = sets
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    let scene = builtin_with(name, &overrides).map_err(|e| e.to_string())?;
    let dry = dry_run(&scene, None, None).map_err(|e| e.to_string())?;
    let out = std::env::temp_dir().join(format!("monolayer-estimates-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let options = RunOptions {
        force: true,
        ..RunOptions::default()
    };
    let started = Instant::now();
    let run = run_scene_into(name, &scene, &out, &mut (), |_| {}, &options);
    let seconds = started.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&out);
    Ok(Measured {
        dry,
        run: run.map_err(|e| e.to_string())?,
        seconds,
    })
}

/// Today's date (UTC), `YYYY-MM-DD`.
fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    // days since 1970-01-01 to a civil date (H. Hinnant's algorithm)
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}")
}

/// The section: one row per case, the estimate's pieces and the run's.
pub fn estimates_report() -> String {
    let mut s = String::new();
    let command = "cargo run --release -- bench --estimates";
    let _ = writeln!(s, "## validate's time estimate\n");
    let _ = writeln!(
        s,
        "_Reproduce: `{command}` · machine: {} · {} · each case's dry run, then its run \
         (frames, pictures and all) into a scratch folder, in one process; ratio = estimate / \
         measured_\n",
        machine(),
        today()
    );
    let table = Table::new(
        &mut s,
        &[
            "scene",
            "estimate (s)",
            "measured (s)",
            "ratio",
            "steps probed",
            "step (ms): estimated / run",
            "remodelling (s): estimated / run",
            "events: expected / run",
            "set-up (s)",
            "command",
        ],
        "lrrrrrrrrl",
    );
    for (label, name, sets) in CASES {
        let cmd = std::iter::once(format!("monolayer run {name}"))
            .chain(sets.iter().map(|s| format!("--set {s}")))
            .collect::<Vec<_>>()
            .join(" ");
        match measure(name, sets) {
            Ok(m) => {
                let (dry, run) = (&m.dry, &m.run);
                let run_step = run.stages.solve_seconds / run.steps.max(1) as f64;
                let expected = if dry.remodel_seconds > 0.0 {
                    format!(
                        "{:.0} / {}",
                        monolayer::run::EVENTS_PER_STEP * dry.steps as f64,
                        run.remodelling_events
                    )
                } else {
                    format!("0 / {}", run.remodelling_events)
                };
                let _ = writeln!(
                    s,
                    "| {label} | {:.2} | {:.2} | {:.2} | {} | {:.2} / {:.2} | {:.2} / {:.2} | {expected} | {:.2} | `{cmd}` |",
                    dry.seconds,
                    m.seconds,
                    dry.seconds / m.seconds,
                    dry.probed_steps,
                    dry.step_seconds * 1e3,
                    run_step * 1e3,
                    dry.remodel_seconds,
                    run.stages.remodel_seconds,
                    dry.setup_seconds,
                );
            }
            Err(e) => {
                let _ = table.error(&mut s, format!("{label}: {e}"));
            }
        }
    }
    let _ = writeln!(
        s,
        "\n_The run's step is its solve time over its steps (the solves after topology events \
         included, so a remodelled run's is larger than a step without them); its remodelling \
         is the re-triangulation, map and new system alone._"
    );
    s
}
