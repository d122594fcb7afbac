//! `bench`: the report (written to a file with `--out`) and the child
//! processes it runs for one size of a table.

use super::print_quietly;

/// One size of the scaling table with the linear solver's (ordering,
/// factor, threads); `flags`: (reuse the factorisation, mixed precision,
/// time a remodelling check).
pub(super) fn scaling_child(
    m: usize,
    (ordering, factor, threads): (&str, &str, &str),
    (reuse, mixed, remodel): (bool, bool, bool),
) -> Result<(), Box<dyn std::error::Error>> {
    use crate::bench::scaling;
    let options = monolayer::solver::LinearOptions {
        ordering: scaling::parse_ordering(ordering).ok_or("unknown ordering")?,
        factor: scaling::parse_factor(factor).ok_or("unknown factor")?,
        precision: precision(mixed),
        threads: scaling::parse_threads(threads)
            .ok_or("unknown factor threads (auto, one, pool)")?,
    };
    let row = scaling::scaling_row_with(m, options, reuse, remodel)?;
    say!("{}", serde_json::to_string(&row)?);
    Ok(())
}

/// The factor's arithmetic of the bench's `--mixed-precision` flag.
fn precision(mixed: bool) -> monolayer::solver::Precision {
    if mixed {
        monolayer::solver::Precision::Mixed
    } else {
        monolayer::solver::Precision::Double
    }
}

pub(super) fn equilibrium_child(
    side: usize,
    newton_only: bool,
    mixed: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let linear = monolayer::solver::LinearOptions {
        precision: precision(mixed),
        ..Default::default()
    };
    let row = crate::bench::equilibrium::equilibrium_row(
        side,
        &monolayer::solver::NewtonOptions::default(),
        linear,
        newton_only,
    )?;
    say!("{}", serde_json::to_string(&row)?);
    Ok(())
}

pub(super) fn bench(
    quick: bool,
    million: bool,
    out: Option<std::path::PathBuf>,
) -> Result<(), Box<dyn std::error::Error>> {
    let plots = out.as_ref().map(|p| {
        p.parent()
            .unwrap_or(std::path::Path::new("."))
            .join("bench")
    });
    let report = crate::bench::report_with_plots(quick, million, plots.as_deref());
    print_quietly(&report)?;
    if let Some(path) = out {
        let cmd = match (quick, million) {
            (true, _) => "cargo run --release -- bench --quick",
            (false, true) => "cargo run --release -- bench --million --out docs/BENCHMARKS.md",
            (false, false) => "cargo run --release -- bench --out docs/BENCHMARKS.md",
        };
        let old = std::fs::read_to_string(&path).ok();
        std::fs::write(
            &path,
            crate::bench::report_file(cmd, &report, old.as_deref()),
        )?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
