//! The scaling section of the report: the synthetic hybrid model to 10⁵
//! cells (10⁶ with `--million`), orderings, factors, remodelling costs.

use super::*;

pub(super) fn section_scaling(s: &mut String, plan: &Plan, tag: &str, plots: Option<&Path>) {
    let sizes: &[usize] = if plan.quick {
        &[10, 20, 33, 101]
    } else {
        &[10, 20, 33, 101, 318]
    };
    let _ = writeln!(s, "\n## 6. Scaling (synthetic hybrid model)\n");
    let _ = writeln!(
        s,
        "{tag}\nThe synthetic hybrid model (`synthetic::hybrid_grid`: a triangulated m×m grid, nodal bar per edge, vertex bar per interior edge, area penalty per interior node — the S5 tissue's coupling without the Delaunay machinery) stretched by {} % in one step and solved by Newton (tolerance 1e-8); each size in its own child process (`monolayer bench --scaling-size m`), so the peak memory (`VmHWM`) is that size's. Per-iteration times are the solve's totals over its iterations; *other* is the line search and the Newton bookkeeping. The default solver (`SparseCholesky::new`): supernodal Cholesky, AMD below {} unknowns and graph nested dissection above, ordering and symbolic analysis once per pattern, the factor's storage and workspace reused; the factorisation and solves on {} (`Threads::Auto`: faer's threads from {} unknowns when rayon has at least {} threads; this run's rayon has {}; section 16).\n",
        scaling::STRAIN * 100.0,
        monolayer::solver::NESTED_DISSECTION_MIN,
        if monolayer::solver::Threads::Auto.pool() {
            "faer's threads"
        } else {
            "one thread"
        },
        monolayer::solver::PARALLEL_MIN,
        monolayer::solver::PARALLEL_MIN_THREADS,
        rayon::current_num_threads()
    );
    let _ = writeln!(
        s,
        "*Topology and remodelling* (per remodelling step, the default rows; the synthetic model has no Delaunay machinery, so they are measured in the same child on the real one): the S5 tissue (`k_D = 1, k_V = 0.1, λ_A = 5`) on the perturbed m×m grid (`tissue::points::perturbed_grid`, amplitude 0.1: the same cells), its nodes stretched affinely by {} % in x and moved by a seeded random displacement of up to {} (a step's non-affine part; it flips about 3 % of the diagonals at every size: column *bars changed*, nodal + vertex bars born and died). *Re-triangulation*: `Topology::build_with_hysteresis` as `remesh` calls it (Delaunay, boundary filtering, cells) and `Topology::diff` against the old topology; *full remodelling*: `remodel::remesh` (re-triangulation, diff, the new tissue, the state and every surviving bar's law carried over, the new model) and `System::new` on it (pattern, scatter map, ordering, symbolic analysis) — a remodelled step without the EPM. Best of 5 below 20000 cells, one run above; after the solve's system is dropped and its peak recorded.\n",
        scaling::STRAIN * 100.0,
        scaling::REMODEL_JITTER
    );
    let table = Table::new(
        s,
        &[
            "cells",
            "DOFs",
            "nnz(K)",
            "nnz(L)",
            "ordering",
            "pattern (s)",
            "ordering + symbolic (s)",
            "iterations",
            "per iteration (s)",
            "assembly",
            "numeric factor",
            "solve",
            "other",
            "re-triangulation per step (s)",
            "full remodelling per step (s)",
            "bars changed",
            "peak memory (MB)",
        ],
        "rrrrlrrrrrrrrrrrr",
    );
    let mut rows: Vec<ScalingRow> = Vec::new();
    let fmt_row = |s: &mut String, r: &ScalingRow, label: &str| {
        let (retriangulate, full, events) = match &r.remodel {
            Some(t) => (
                format!("{:.4}", t.retriangulate),
                format!("{:.4}", t.full()),
                format!("{}", t.nodal_events + t.vertex_events),
            ),
            None => ("–".into(), "–".into(), "–".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {label} | {:.3} | {:.3} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {retriangulate} | {full} | {events} | {:.0} |",
            r.cells,
            r.dofs,
            r.nnz,
            r.factor_nnz,
            r.pattern,
            r.ordering_seconds + r.symbolic,
            r.iterations,
            r.per_iteration(),
            r.assembly,
            r.numeric,
            r.solve,
            r.other,
            r.peak_bytes / 1e6
        );
    };
    for &m in sizes {
        match scaling_row_isolated(m, "auto", "auto", false, false, true) {
            Ok(r) => {
                fmt_row(s, &r, &r.ordering);
                rows.push(r);
            }
            Err(e) => {
                let _ = table.error(s, format_args!("m = {m}: {e}"));
            }
        }
    }
    // variants of the largest size
    let big = *sizes.last().unwrap_or(&101);
    let mut variants: Vec<(&str, &str, bool, bool, &str)> = vec![
        ("amd", "auto", false, false, "AMD (faer's default)"),
        (
            "auto",
            "auto",
            false,
            true,
            "mixed precision (f32 factor, f64 refinement)",
        ),
        (
            "auto",
            "auto",
            true,
            false,
            "factorisation reuse (modified Newton)",
        ),
        (
            "auto",
            "auto",
            true,
            true,
            "mixed precision + factorisation reuse",
        ),
    ];
    if !plan.quick {
        variants.push(("nd", "simplicial", false, false, "ND, simplicial"));
    }
    let mut variant_rows = Vec::new();
    for (ord, fac, reuse, mixed, label) in variants {
        if fac == "simplicial" && big > 101 {
            // a simplicial factor at 10⁵ cells takes minutes: shown at 10⁴
            match scaling_row_isolated(101, ord, fac, reuse, mixed, false) {
                Ok(r) => {
                    fmt_row(s, &r, label);
                    variant_rows.push((label, r));
                }
                Err(e) => {
                    let _ = table.error(s, format_args!("{label}: {e}"));
                }
            }
            continue;
        }
        match scaling_row_isolated(big, ord, fac, reuse, mixed, false) {
            Ok(r) => {
                fmt_row(s, &r, label);
                variant_rows.push((label, r));
            }
            Err(e) => {
                let _ = table.error(s, format_args!("{label}: {e}"));
            }
        }
    }
    // a million cells, on request, with the default solver
    const MILLION_M: usize = 1001;
    if plan.million && !plan.quick {
        let label = "NestedDissection (default), 10⁶ cells";
        match scaling_row_isolated(MILLION_M, "auto", "auto", false, false, false) {
            Ok(r) => {
                fmt_row(s, &r, label);
                variant_rows.push((label, r));
            }
            Err(e) => {
                let _ = table.error(s, format_args!("{label}: {e}"));
            }
        }
    }
    // growth exponents over the sizes ≥ 361 cells
    let fit = |f: &dyn Fn(&ScalingRow) -> f64| {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.cells >= 361)
            .map(|r| (r.cells as f64, f(r)))
            .collect();
        growth_exponent(&pts)
    };
    let _ = writeln!(
        s,
        "\nFitted growth exponents (time or memory ∝ cells^p, least squares over the sizes from 361 cells): per iteration {:.2}, assembly {:.2}, numeric factorisation {:.2}, solve {:.2}, nnz(L) {:.2}, peak memory {:.2}, pattern build {:.2}; per remodelling step: re-triangulation {:.2}, full remodelling {:.2} (of which `remesh` {:.2}, `System::new` {:.2}).",
        fit(&|r| r.per_iteration()),
        fit(&|r| r.assembly),
        fit(&|r| r.numeric),
        fit(&|r| r.solve),
        fit(&|r| r.factor_nnz as f64),
        fit(&|r| r.peak_bytes),
        fit(&|r| r.pattern),
        fit(&|r| r.remodel.as_ref().map_or(f64::NAN, |t| t.retriangulate)),
        fit(&|r| r.remodel.as_ref().map_or(f64::NAN, |t| t.full())),
        fit(&|r| r.remodel.as_ref().map_or(f64::NAN, |t| t.remesh)),
        fit(&|r| r.remodel.as_ref().map_or(f64::NAN, |t| t.system)),
    );
    if let Some(top) = rows.last() {
        let per = top.per_iteration();
        let linear = top.numeric + top.solve;
        let rest = top.assembly + top.other;
        let _ = writeln!(
            s,
            "\nAt {} cells: {:.2} s per Newton iteration against the 1.5 s target ({}); the numeric factorisation is {:.0} % of it, the solve {:.0} %, assembly {:.0} %, the rest {:.0} %. Everything but the linear solve is {:.2}× the solve (target ≤ 0.5×). Peak memory {:.2} GB (target ≤ 2 GB).",
            top.cells,
            per,
            if per <= 1.5 {
                "met".to_string()
            } else {
                format!("missed by {:.1}×, {:.2} s over", per / 1.5, per - 1.5)
            },
            100.0 * top.numeric / per,
            100.0 * top.solve / per,
            100.0 * top.assembly / per,
            100.0 * top.other / per,
            rest / linear,
            top.peak_bytes / 1e9
        );
        match &top.remodel {
            Some(t) => {
                // a remodelled load step: the solve's iterations, then one
                // remodelling
                let k = top.iterations.max(1) as f64;
                let _ = writeln!(
                    s,
                    "With topology and remodelling, per load step of this solve's {} iterations followed by one remodelling: re-triangulation + diff {:.3} s, full remodelling {:.3} s (`remesh` {:.3} s — {:.3} s of it the re-triangulation — and `System::new` {:.3} s; {} bars changed; the tissue's first build {:.3} s), i.e. {:.2}× one iteration. Everything but the linear solve is then {:.2}× the solve (target ≤ 0.5×: {}); with only the re-triangulation (a step whose topology did not change) {:.2}×. The remodelling check's own peak memory: {:.2} GB.",
                    top.iterations,
                    t.retriangulate,
                    t.full(),
                    t.remesh,
                    t.retriangulate,
                    t.system,
                    t.nodal_events + t.vertex_events,
                    t.build,
                    t.full() / per,
                    (k * rest + t.full()) / (k * linear),
                    if (k * rest + t.full()) / (k * linear) <= 0.5 {
                        "met".to_string()
                    } else {
                        format!(
                            "missed by {:.1}×",
                            (k * rest + t.full()) / (k * linear) / 0.5
                        )
                    },
                    (k * rest + t.retriangulate) / (k * linear),
                    t.peak_bytes / 1e9
                );
                let _ = writeln!(
                    s,
                    "A remodelled run rebuilds on the previous system's ordering (`System::rebuilt_in`: pattern, scatter map and symbolic analysis, the ordering repaired where new bars cross its separators, not computed again, the factor in the previous one's storage): {:.3} s instead of `System::new`'s {:.3} s, the whole remodelling step {:.3} s, {:.2}× one iteration (the issue's ≤ 0.5× for re-triangulation, transfer and rebuild, the map aside: {}).",
                    t.rebuilt,
                    t.system,
                    t.full_rebuilt(),
                    t.full_rebuilt() / per,
                    if t.full_rebuilt() / per <= 0.5 {
                        "met".to_string()
                    } else {
                        format!("missed by {:.1}×", t.full_rebuilt() / per / 0.5)
                    }
                );
                let _ = writeln!(
                    s,
                    "Writing this tissue's ParaView frame (`output::write_vtm`, {:.0} MB): {:.3} s, {:.2}× one iteration — what every step of a run that writes frames pays at this size (`run --frames-every N` writes fewer).",
                    t.frame_bytes / 1e6,
                    t.frame,
                    t.frame / per
                );
            }
            None => {
                let _ = writeln!(s, "(No remodelling check at {} cells.)", top.cells);
            }
        }
        for (label, v) in &variant_rows {
            if v.cells == top.cells {
                let _ = writeln!(
                    s,
                    "{label} at the same size: {} iterations ({} factorisations{}), {:.2} s per iteration ({:.2}× the default's; target 1.5 s {}), the whole solve {:.2}× the default's; numeric factorisation {:.2} s each; nnz(L) {:.2}×; peak memory {:.2} GB.",
                    v.iterations,
                    v.factorizations,
                    if v.refinements > 0 {
                        format!(", {} refinement steps", v.refinements)
                    } else {
                        String::new()
                    },
                    v.per_iteration(),
                    v.per_iteration() / per,
                    if v.per_iteration() <= 1.5 {
                        "met".to_string()
                    } else {
                        format!("missed by {:.1}×", v.per_iteration() / 1.5)
                    },
                    v.newton / top.newton,
                    v.numeric * v.iterations as f64 / v.factorizations.max(1) as f64,
                    v.factor_nnz as f64 / top.factor_nnz as f64,
                    v.peak_bytes / 1e9
                );
            } else if let Some(same) = rows.iter().find(|r| r.cells == v.cells) {
                let _ = writeln!(
                    s,
                    "{label} at {} cells: numeric factorisation {:.2}× the default's (supernodal), nnz(L) {:.2}×.",
                    v.cells,
                    v.numeric / same.numeric,
                    v.factor_nnz as f64 / same.factor_nnz as f64
                );
            }
        }
        // the million-cell row against the default solver at the top size
        let million = variant_rows
            .iter()
            .map(|(_, v)| v)
            .find(|v| v.cells > top.cells);
        match million {
            Some(m) => {
                let r = top;
                let p = |a: f64, b: f64| (a / b).ln() / (m.cells as f64 / r.cells as f64).ln();
                let _ = writeln!(
                    s,
                    "At {} cells (default solver): {} iterations ({} factorisations), {:.2} s per iteration, the whole solve {:.1} s, numeric factorisation {:.1} s each, nnz(L) {}, peak memory {:.1} GB; from {} cells with the same solver time per iteration grows as cells^{:.2}, memory as cells^{:.2}.",
                    m.cells,
                    m.iterations,
                    m.factorizations,
                    m.per_iteration(),
                    m.newton,
                    m.numeric * m.iterations as f64 / m.factorizations.max(1) as f64,
                    m.factor_nnz,
                    m.peak_bytes / 1e9,
                    r.cells,
                    p(m.per_iteration(), r.per_iteration()),
                    p(m.peak_bytes, r.peak_bytes)
                );
            }
            _ if !plan.million && !plan.quick => {
                let _ = writeln!(
                    s,
                    "10⁶ cells are not in this run: `cargo run --release -- bench --million --out docs/BENCHMARKS.md` adds the row (the default solver; about ten times the memory of the 10⁵ rows, and minutes per factorisation)."
                );
            }
            _ => {}
        }
    }
    let series = |name: &str, f: &dyn Fn(&ScalingRow) -> f64| {
        (
            name.to_string(),
            rows.iter()
                .map(|r| (lg(r.cells as f64), lg(f(r))))
                .collect::<Vec<_>>(),
        )
    };
    let remodel_series = |name: &str, f: &dyn Fn(&scaling::RemodelTiming) -> f64| {
        (
            name.to_string(),
            rows.iter()
                .filter_map(|r| r.remodel.as_ref().map(|t| (r.cells, f(t))))
                .filter(|&(_, y)| y > 0.0 && y.is_finite())
                .map(|(c, y)| (lg(c as f64), lg(y)))
                .collect::<Vec<_>>(),
        )
    };
    plot(
        s,
        plots,
        "scaling.png",
        "Synthetic hybrid model: time per Newton iteration by stage, remodelling per step",
        (
            "log10 cells",
            "log10 seconds (per iteration; remodelling per step)",
        ),
        &[
            series("total", &|r| r.per_iteration()),
            series("assembly", &|r| r.assembly),
            series("numeric factorisation", &|r| r.numeric),
            series("solve", &|r| r.solve),
            remodel_series("re-triangulation + diff (per step)", &|t| t.retriangulate),
            remodel_series("full remodelling (per step)", &|t| t.full()),
        ],
    );
    plot(
        s,
        plots,
        "memory.png",
        "Synthetic hybrid model: peak memory",
        ("log10 cells", "log10 peak resident memory (MB)"),
        &[series("VmHWM", &|r| r.peak_bytes / 1e6)],
    );
}
