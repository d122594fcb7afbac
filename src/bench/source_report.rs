//! The source's table 4.2 against ours, the price of each effect, and the
//! assembly of the synthetic model.

use super::*;

pub(super) fn section_table_4_2(s: &mut String, plan: &Plan, tag: &str) {
    let _ = writeln!(
        s,
        "\n## 7. The source's table 4.2 (S5, 81 cells, whole run)\n"
    );
    let _ = writeln!(
        s,
        "{tag}\nS5 (30 % in 60 steps) with each combination of networks (nodal only: `k_D = 1`; vertex only: `k_V = 1` with the nodal network inhibited as the source inhibits one, `k_D = {:e} k_V` (MODEL.md §12b.8), not removed; both: `k_D = 1, k_V = 0.1`), area penalty (`λ_A = 5 max(k)` or off) and remodelling (Delaunay at the events inside each step (MODEL.md §12b.9), refresh + full consistent EPM, or a fixed topology). Column *nodal events* counts the nodal bars born and died over the run: the vertex-only cells meet flip cycles (a quad's diagonal flipping back and forth, docs/STABILITY.md): a diagonal born a second time in a step ends that step's event search, the rest left to the remodelling after the step. Remodelled with areas, a cell whose ring changes keeps its pressure `A − A_m0` (`AreaTransfer::KeepPressure`): keeping `A_m0` (spec §8), the barycentric ring's jump in area at a neighbour change is a large pressure jump that starts Newton far from equilibrium and crumples the tissue — the row *{}* shows it (a final energy far above the pressure-keeping run's, or a step where Newton fails — which of the two depends on round-off, see docs/STABILITY.md), outside the 12 source cells. Ours: the whole run (tissue build included), best of {}; source: MATLAB seconds (MODEL.md §10).\n",
        scenes::VERTEX_ONLY_NODAL_STIFFNESS,
        scenes::KEPT_REFERENCE,
        plan.scene_repeats.max(2)
    );
    let table = Table::new(
        s,
        &[
            "networks",
            "remodelling",
            "λ_A",
            "ours (ms)",
            "of which remodelling (ms)",
            "Newton iterations (most in a step)",
            "nodal events",
            "ms per iteration",
            "final energy",
            "source (s)",
            "source / ours",
        ],
        "lllrrrrrrrr",
    );
    let mut ratios = Vec::new();
    let mut slow = Vec::new();
    let mut failed = 0;
    for c in scenes::table_4_2(plan.scene_repeats.max(2)) {
        let _ = match c {
            Ok(c) => {
                let ratio = c.source / c.seconds;
                let counted = c.networks != scenes::KEPT_REFERENCE;
                if counted {
                    ratios.push(ratio);
                }
                if ratio < 1000.0 && counted {
                    slow.push(format!(
                        "{} / {} / λ_A {} ({ratio:.0}×: {} Newton iterations, up to {} in a step, remodelling {:.0} % of the time)",
                        c.networks,
                        if c.remodel { "remodelled" } else { "fixed" },
                        if c.areas { "> 0" } else { "= 0" },
                        c.iterations,
                        c.max_step_iterations,
                        100.0 * c.remodel_seconds / c.seconds
                    ));
                }
                writeln!(
                    s,
                    "| {} | {} | {} | {:.1} | {:.1} | {} ({}) | {} | {:.2} | {:.3} | {:.0} | {:.0}× |",
                    c.networks,
                    if c.remodel { "Delaunay + EPM" } else { "fixed" },
                    if c.areas { "> 0" } else { "0" },
                    c.seconds * 1e3,
                    c.remodel_seconds * 1e3,
                    c.iterations,
                    c.max_step_iterations,
                    c.nodal_events,
                    (c.seconds - c.remodel_seconds) * 1e3 / c.iterations.max(1) as f64,
                    c.final_energy,
                    c.source,
                    ratio
                )
            }
            Err(e) => {
                // the kept-reference row (its label leads the message) is
                // not one of the source's cells
                if !e.starts_with(scenes::KEPT_REFERENCE) {
                    failed += 1;
                }
                table.error(s, format_args!("error: {e}"))
            }
        };
    }
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    let _ = writeln!(
        s,
        "\nSpeed-up over the source: {lo:.0}× to {hi:.0}× over the {} cells that ran (target ≥ 1000× in every cell: {}{}).",
        ratios.len(),
        if lo >= 1000.0 && failed == 0 {
            "met"
        } else {
            "missed"
        },
        if failed > 0 {
            format!("; {failed} cell(s) did not run to the end")
        } else {
            String::new()
        }
    );
    if !slow.is_empty() {
        let _ = writeln!(
            s,
            "\nBelow 1000×: {}. Per Newton iteration these runs cost about what the others do (column *ms per iteration*); the gap is the iteration count — a soft vertex-only network, the events a step takes (each one more solve), or remodelling with areas, where a changed topology starts Newton far from equilibrium — and, with remodelling, the re-triangulation and map.",
            slow.join("; ")
        );
    }
}

pub(super) fn section_effects(s: &mut String, plan: &Plan, tag: &str) {
    let repeats = plan.repeats.min(5);
    let _ = writeln!(
        s,
        "\n## 8. The price of each effect (S5 geometry, 81 cells, fixed topology)\n"
    );
    let _ = writeln!(
        s,
        "{tag}\n30 % stretch in {} steps; best of {repeats} runs. Absent effects build no elements and no DOFs.\n",
        plan.steps
    );
    let table = Table::new(
        s,
        &[
            "scene",
            "DOFs",
            "elements",
            "wall time (ms)",
            "Newton iterations",
            "final reaction",
        ],
        "lrrrrr",
    );
    for row in effect_timings(plan.steps, repeats) {
        let _ = match row {
            Ok(e) => writeln!(
                s,
                "| {} | {} | {} | {:.1} | {} | {:.4} |",
                e.label,
                e.dofs,
                e.elements,
                e.seconds * 1e3,
                e.iterations,
                e.reaction
            ),
            Err(e) => table.error(s, format_args!("{e}")),
        };
    }
}

pub(super) fn section_assembly(s: &mut String, plan: &Plan, tag: &str) {
    let threads = rayon::current_num_threads();
    let _ = writeln!(
        s,
        "\n## Assembly of the synthetic hybrid model (pattern reused)\n"
    );
    let _ = writeln!(
        s,
        "{tag}\nRegular triangulated grid at rest: a nodal bar per edge, a vertex bar per interior edge, an area penalty per interior node. Best of {} (pattern: once).\n",
        plan.repeats
    );
    Table::new(
        s,
        &[
            "cells",
            "free DOFs",
            "elements",
            "nnz (lower)",
            "model build (s)",
            "pattern + scatter map (s)",
            "values, 1 thread (s)",
            &format!("values, {threads} threads (s)"),
            "energy only (s)",
        ],
        "rrrrrrrrr",
    );
    let sizes: &[usize] = if plan.quick {
        &[33, 101]
    } else {
        &[33, 101, 318]
    };
    for &m in sizes {
        let a = assembly_timing(m, if m > 200 { 3 } else { plan.repeats });
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.3} | {:.3} | {:.4} | {:.4} | {:.4} |",
            a.cells,
            a.dofs,
            a.elements,
            a.nnz,
            a.build,
            a.pattern,
            a.values_serial,
            a.values_parallel,
            a.energy
        );
    }
}
