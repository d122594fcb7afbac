//! Benchmarks that time themselves. `monolayer bench` prints the report
//! (and writes it with `--out`, its plots in `bench/` next to it); claims
//! are ratios measured in one run, absolute times are best-of-N on a noisy
//! shared machine.
//!
//! * [`elements`] — element evaluation along every derivation path, cell
//!   area by ring size, assembly of the synthetic model, the price of each
//!   effect;
//! * [`driver`] — the instrumented Newton driver (timed assembly, FD
//!   tangents, peak memory) the scene and scaling tables share;
//! * [`accuracy`] — error against time step (S8 single bar, closed form);
//! * [`scenes`] — tangent path, Newton tolerance, ξ-relaxation, EPM and the
//!   source's table 4.2 on S5/S6;
//! * `three_d` — the 3D systems: tetrahedralisation, Newton on an
//!   aggregate, MLLE, the soft-mode penalty;
//! * [`scaling`] — the synthetic hybrid model to 10⁵ cells, one child
//!   process per size (the binary re-launches itself: the benchmarks live
//!   in the `monolayer` binary, not in the library);
//! * [`equilibrium`] — time to equilibrium of a pre-stressed vertex model,
//!   Newton against argmin's L-BFGS in the same child process;
//! * `local_map` — `--local-map`: the local Equilibrium-Preserving Map
//!   against the global one, 10³ to 10⁵ cells;
//! * `time_estimates` — `--estimates`: `validate`'s time estimate
//!   against the measured run (S5, S7, S7-large, S5 at 10⁴ cells);
//! * `hard_cases` — `--hard`: Newton's hard cases (a sheared Mikado
//!   network, a hanging sheet, S5 on tilted planes), the line search
//!   against the trust region.
//!
//! The report's sections are rendered in `accuracy_report.rs`,
//! `solver_report.rs`, `scaling_report.rs` and `source_report.rs`; this
//! file holds the plan, the table writer and the orchestration.

pub mod accuracy;
mod accuracy_report;
pub mod driver;
pub mod elements;
pub mod equilibrium;
mod hard_cases;
mod local_map;
pub mod scaling;
mod scaling_report;
pub mod scenes;
mod solver_report;
mod source_report;
mod three_d;
mod time_estimates;

use accuracy_report::*;
use scaling_report::*;
use solver_report::*;
use source_report::*;
use three_d::section_3d;

pub use elements::*;
pub use hard_cases::hard_report;
pub use local_map::local_map_report;
pub use time_estimates::estimates_report;

use monolayer::output::plot_series;
use monolayer::scenes::wound::WoundHealing;
use scaling::{ScalingRow, growth_exponent, scaling_row_isolated};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// What the report runs: sizes and repeats.
#[derive(Clone, Copy, Debug)]
struct Plan {
    quick: bool,
    /// Add a 10⁶-cell row to the scaling table.
    million: bool,
    repeats: usize,
    scene_repeats: usize,
    steps: usize,
}
/// A Markdown table of the report: written header first, then rows; an
/// error row (a case that failed) spans the table's width.
#[derive(Clone, Copy)]
struct Table {
    columns: usize,
}

impl Table {
    /// Writes the header: the columns' titles and their alignment, one
    /// letter per column (`l` left, `c` centred, `r` right).
    fn new(s: &mut String, titles: &[&str], align: &str) -> Table {
        debug_assert_eq!(titles.len(), align.len(), "{titles:?}");
        let _ = writeln!(s, "| {} |", titles.join(" | "));
        let rule: String = align
            .chars()
            .map(|a| match a {
                'l' => "---|",
                'c' => ":---:|",
                _ => "---:|",
            })
            .collect();
        let _ = writeln!(s, "|{rule}");
        Table {
            columns: titles.len(),
        }
    }

    /// A row that says what failed, the other cells empty.
    fn error(self, s: &mut String, message: impl std::fmt::Display) -> std::fmt::Result {
        writeln!(s, "| {message} |{}", " |".repeat(self.columns - 1))
    }
}

/// The machine line of every table.
fn machine() -> String {
    let memory = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|m| {
            m.lines()
                .next()
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or("unknown memory".to_string(), |kb| {
            format!("{:.0} GiB", kb / 1048576.0)
        });
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cores} cores, {memory}")
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|l| l.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

/// Writes a plot, noting a failure in the report instead of aborting.
fn plot(
    s: &mut String,
    dir: Option<&Path>,
    file: &str,
    title: &str,
    axes: (&str, &str),
    series: &[(String, Vec<(f64, f64)>)],
) {
    let Some(dir) = dir else { return };
    let path = dir.join(file);
    match plot_series(&path, title, axes.0, axes.1, series, (1000, 650)) {
        Ok(()) => {
            let _ = writeln!(s, "\n![{title}](bench/{file})\n");
        }
        Err(e) => {
            let _ = writeln!(s, "\n(plot {file} failed: {e})\n");
        }
    }
}

fn lg(x: f64) -> f64 {
    x.max(1e-300).log10()
}

/// The line of docs/BENCHMARKS.md after which come the sections measured by
/// their own commands (time to equilibrium at 10⁵ cells, the predictor, the
/// ordering):
/// `monolayer bench --out` rewrites what is above it and keeps the rest.
pub const OWN_COMMANDS_MARKER: &str = "<!-- Sections below are measured by their own commands (each names it); `bench --out` keeps them. -->";

/// docs/BENCHMARKS.md: its title, the command that regenerates it, the
/// `report`, and the sections after [`OWN_COMMANDS_MARKER`] of the `old`
/// file, kept.
pub fn report_file(cmd: &str, report: &str, old: Option<&str>) -> String {
    let kept = old
        .and_then(|old| old.find(OWN_COMMANDS_MARKER).map(|i| &old[i..]))
        .unwrap_or_default();
    format!(
        "# Benchmarks\n\nRegenerate with `{cmd}`.\n\n{}\n\n{kept}",
        report.trim_end()
    )
}

/// The time-to-equilibrium section alone (`monolayer bench
/// --equilibrium`).
pub fn equilibrium_report(quick: bool, large: bool) -> String {
    let _ = scaling::child_exe();
    let plan = Plan {
        quick,
        million: large,
        repeats: 1,
        scene_repeats: 1,
        steps: 0,
    };
    let cmd = match (quick, large) {
        (true, _) => "cargo run --release -- bench --equilibrium --quick",
        (false, false) => "cargo run --release -- bench --equilibrium",
        (false, true) => "cargo run --release -- bench --equilibrium --million",
    };
    let tag = format!("_Reproduce: `{cmd}` · machine: {}._\n", machine());
    let mut s = String::new();
    equilibrium::section_equilibrium(&mut s, &plan, &tag);
    scaling::remove_child_exe();
    s
}

/// The source's table 4.2 alone (`monolayer bench --table`).
pub fn table_report(quick: bool) -> String {
    let plan = Plan {
        quick,
        million: false,
        repeats: 1,
        scene_repeats: if quick { 2 } else { 3 },
        steps: 60,
    };
    let cmd = if quick {
        "cargo run --release -- bench --table --quick"
    } else {
        "cargo run --release -- bench --table"
    };
    let tag = format!("_Reproduce: `{cmd}` · machine: {}._\n", machine());
    let mut s = String::new();
    section_table_4_2(&mut s, &plan, &tag);
    s
}

/// Runs every benchmark and renders a Markdown report, with a 10⁶-cell row
/// in the scaling table if `million` (the default solver: minutes and
/// ≈ 12 GB), writing plots into `plots` (created if missing; the report
/// links them as `bench/<file>`).
pub fn report_with_plots(quick: bool, million: bool, plots: Option<&Path>) -> String {
    let started = Instant::now();
    // copy the binary for the scaling children now, before anything can
    // replace it
    let _ = scaling::child_exe();
    let plan = Plan {
        quick,
        million,
        repeats: if quick { 9 } else { 25 },
        scene_repeats: if quick { 1 } else { 3 },
        steps: if quick { 10 } else { 60 },
    };
    if let Some(d) = plots {
        let _ = std::fs::create_dir_all(d);
    }
    let cmd = match (quick, million) {
        (true, _) => "cargo run --release -- bench --quick",
        (false, true) => "cargo run --release -- bench --million --out docs/BENCHMARKS.md",
        (false, false) => "cargo run --release -- bench --out docs/BENCHMARKS.md",
    };
    let tag = format!("_Reproduce: `{cmd}` · machine: {}._\n", machine());
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Machine: {}; {} threads available to rayon; load average {} when the run started (the machine is shared with other builds: absolute times are noisy, every figure is a best of N, and claims are ratios measured in this one run).\n",
        machine(),
        rayon::current_num_threads(),
        load_average()
    );
    let _ = writeln!(
        s,
        "Contents: 1 accuracy vs time step · 2 accuracy vs Newton tolerance · 3 tangent path (elements and whole scene, FD Jacobian) · 4 ξ-relaxation · 5 EPM · 6 scaling to 10⁵ cells · 7 the source's table 4.2 · 8 the price of each effect · assembly of the synthetic model · 9 three dimensions (tetrahedralisation, aggregates, MLLE, the mode penalty); 10 time to equilibrium, Newton against L-BFGS; measured by their own commands, after them: 11 time to equilibrium at 10⁵ cells and the levers not kept · 12 the load-step predictor · 13 the fill-reducing ordering, ours against METIS · 14 remodelled scenes at 10⁴ cells end to end · 15 table 4.2 against the program of 2026-12-13.\n"
    );
    section_time_step(&mut s, &plan, &tag, plots);
    section_wound_time_step(&mut s, &plan, &tag);
    section_tolerance(&mut s, &plan, &tag, plots);
    section_tangent_path(&mut s, &plan, &tag);
    section_xi(&mut s, &plan, &tag, plots);
    section_epm(&mut s, &plan, &tag);
    section_scaling(&mut s, &plan, &tag, plots);
    section_table_4_2(&mut s, &plan, &tag);
    section_effects(&mut s, &plan, &tag);
    section_assembly(&mut s, &plan, &tag);
    section_3d(&mut s, &plan, &tag);
    equilibrium::section_equilibrium(&mut s, &plan, &tag);
    scaling::remove_child_exe();
    let _ = writeln!(
        s,
        "\nWhole report: {:.0} s of wall time.",
        started.elapsed().as_secs_f64()
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regenerating the report replaces what is above the marker and keeps
    /// the sections below it, word for word; a file without the marker (or
    /// none) keeps nothing.
    #[test]
    fn the_report_file_keeps_the_sections_measured_by_their_own_commands() {
        let own = format!("{OWN_COMMANDS_MARKER}\n\n## 10. Kept\n\nfigures\n");
        let old = format!("# Benchmarks\n\nold report\n\n{own}");
        let new = report_file("cmd", "## 1. New\n\n", Some(&old));
        assert_eq!(
            new,
            format!("# Benchmarks\n\nRegenerate with `cmd`.\n\n## 1. New\n\n{own}")
        );
        assert!(!new.contains("old report"));
        let fresh = report_file("cmd", "## 1. New\n", Some("# Benchmarks\n\nold\n"));
        assert_eq!(
            fresh,
            "# Benchmarks\n\nRegenerate with `cmd`.\n\n## 1. New\n\n"
        );
        assert_eq!(report_file("cmd", "## 1. New", None), fresh);
    }
}
