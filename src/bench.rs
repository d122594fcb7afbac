//! Benchmarks that time themselves: element evaluation along every
//! derivation path, cell-area cost by ring size, and assembly of a large
//! synthetic hybrid model. `monolayer bench` prints the tables (and writes
//! them to a file with `--out`); figures are ratios measured in one run.

use crate::assembly::Assembler;
use crate::synthetic::hybrid_grid;
use monolayer_elements::check::law_samples;
use monolayer_elements::check::samples::{self, Rng};
use monolayer_elements::{Element, EvalPath, MAX_DOFS};
use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

/// Nanoseconds per evaluation of each element of `cases` along `path`, one
/// sweep over all cases.
pub fn ns_per_eval<E: Element>(cases: &[(E, Vec<f64>)], path: EvalPath) -> f64 {
    let mut g = [0.0; MAX_DOFS];
    let mut h = vec![0.0; MAX_DOFS * MAX_DOFS];
    let t = Instant::now();
    let mut acc = 0.0;
    for (e, u) in cases {
        let n = u.len();
        acc += e.evaluate(path, black_box(u), &mut g[..n], &mut h[..n * n]);
        acc += h[n * n - 1];
    }
    black_box(acc);
    t.elapsed().as_secs_f64() / cases.len() as f64 * 1e9
}

/// The best of `repeats` sweeps per path, the paths interleaved so that a
/// burst of machine noise hits them alike.
pub fn best_interleaved<E: Element>(
    cases: &[(E, Vec<f64>)],
    paths: &[EvalPath],
    repeats: usize,
) -> Vec<f64> {
    let mut best = vec![f64::INFINITY; paths.len()];
    for _ in 0..repeats {
        for (b, &p) in best.iter_mut().zip(paths) {
            *b = b.min(ns_per_eval(cases, p));
        }
    }
    best
}

/// One row of the element table.
#[derive(Clone, Debug)]
pub struct ElementTiming {
    /// Element and configuration.
    pub label: String,
    /// Local DOFs (mean over the samples).
    pub dofs: f64,
    /// Hand-derived path, ns.
    pub hand: f64,
    /// The element's AD path, ns.
    pub ad: f64,
    /// Full forward AD over every DOF pair, ns.
    pub full_ad: f64,
}

fn time_kind<E: Element>(label: &str, cases: &[(E, Vec<f64>)], repeats: usize) -> ElementTiming {
    let fast = best_interleaved(cases, &[EvalPath::Fast, EvalPath::Ad], repeats);
    let full = best_interleaved(
        &cases[..cases.len().div_ceil(8)],
        &[EvalPath::FullAd],
        repeats.div_ceil(2),
    );
    ElementTiming {
        label: label.to_string(),
        dofs: cases.iter().map(|(_, u)| u.len() as f64).sum::<f64>() / cases.len() as f64,
        hand: fast[0],
        ad: fast[1],
        full_ad: full[0],
    }
}

/// Times every built-in element over `n` random states.
pub fn element_timings(n: usize, repeats: usize) -> Vec<ElementTiming> {
    let mut r = samples::rng(11);
    macro_rules! kind {
        ($label:expr, $f:expr) => {{
            let cases: Vec<_> = (0..n).map(|_| $f(&mut r)).collect();
            time_kind($label, &cases, repeats)
        }};
    }
    vec![
        kind!("nodal bar", samples::nodal_bar),
        kind!("vertex bar, fixed ξ", |r: &mut Rng| samples::vertex_bar(
            r, 0
        )),
        kind!("vertex bar, both ξ relaxed", |r: &mut Rng| {
            samples::vertex_bar(r, 2)
        }),
        kind!("cell area, fixed ξ, ring 4–12", |r: &mut Rng| {
            samples::cell_area(r, 0.0)
        }),
        kind!("cell area, half ξ relaxed", |r: &mut Rng| {
            samples::cell_area(r, 0.5)
        }),
        kind!("ξ-penalty", samples::xi_penalty),
        kind!("nodal load", samples::nodal_load),
        kind!("nodal bar, active law", law_samples::active),
        kind!("nodal bar, power law", law_samples::power_law),
        kind!("nodal bar, Maxwell", law_samples::maxwell),
        kind!("nodal bar, dashpot", law_samples::dashpot),
    ]
}

/// Cell-area cost by ring size (fixed ξ), hand and AD paths, ns.
pub fn cell_area_by_ring(n: usize, repeats: usize) -> Vec<(usize, usize, f64, f64)> {
    let mut r = samples::rng(5);
    let mut by_size: Vec<Vec<_>> = vec![Vec::new(); 13];
    while by_size[4..].iter().any(|v| v.len() < n) {
        let (c, u) = samples::cell_area(&mut r, 0.0);
        let m = c.ring.len();
        if by_size[m].len() < n {
            by_size[m].push((c, u));
        }
    }
    (4..=12)
        .map(|m| {
            let cases = &by_size[m];
            let dofs = cases[0].1.len();
            let t = best_interleaved(cases, &[EvalPath::Fast, EvalPath::Ad], repeats);
            (m, dofs, t[0], t[1])
        })
        .collect()
}

/// Assembly of the synthetic hybrid grid of `m × m` squares.
#[derive(Clone, Debug)]
pub struct AssemblyTiming {
    /// Interior cells.
    pub cells: usize,
    /// Free DOFs.
    pub dofs: usize,
    /// Stored tangent entries (lower triangle).
    pub nnz: usize,
    /// Elements.
    pub elements: usize,
    /// Building the model (s).
    pub build: f64,
    /// Pattern and scatter map (s), once per topology.
    pub pattern: f64,
    /// Residual + tangent values, one thread (s).
    pub values_serial: f64,
    /// Residual + tangent values, all threads (s).
    pub values_parallel: f64,
    /// Energy only (s), as in a line-search trial.
    pub energy: f64,
}

/// Times assembly on the synthetic grid (best of `repeats`).
pub fn assembly_timing(m: usize, repeats: usize) -> AssemblyTiming {
    let t = Instant::now();
    let (model, u, constraints) = hybrid_grid(m, 0.0).expect("the synthetic grid is well formed");
    let build = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut asm = Assembler::new(&model, &constraints).expect("sizes match");
    let pattern = t.elapsed().as_secs_f64();
    let mut g = vec![0.0; u.len()];
    let mut values = vec![0.0; asm.nnz()];
    let best = |asm: &Assembler, f: &mut dyn FnMut(&Assembler)| {
        (0..repeats)
            .map(|_| {
                let t = Instant::now();
                f(asm);
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    asm.parallel = false;
    let values_serial = best(&asm, &mut |a| {
        black_box(a.assemble(&model, &u, &mut g, Some(&mut values)));
    });
    asm.parallel = true;
    let values_parallel = best(&asm, &mut |a| {
        black_box(a.assemble(&model, &u, &mut g, Some(&mut values)));
    });
    let energy = best(&asm, &mut |a| {
        black_box(a.energy(&model, &u));
    });
    AssemblyTiming {
        cells: (m - 1) * (m - 1),
        dofs: asm.free().len(),
        nnz: asm.nnz(),
        elements: model.n_elements(),
        build,
        pattern,
        values_serial,
        values_parallel,
        energy,
    }
}

/// One row of the price-of-each-effect table.
#[derive(Clone, Debug)]
pub struct EffectTiming {
    /// What the scene simulates.
    pub label: &'static str,
    /// Unknowns (global DOFs).
    pub dofs: usize,
    /// Elements.
    pub elements: usize,
    /// Wall time of the run (s), best of the repeats.
    pub seconds: f64,
    /// Newton iterations over the run.
    pub iterations: usize,
    /// Final reaction.
    pub reaction: f64,
}

/// S5's geometry (81 cells, 30 % in `steps` steps) with effects switched on
/// one after another: what simulating only what a scene needs saves.
pub fn effect_timings(steps: usize, repeats: usize) -> Vec<Result<EffectTiming, String>> {
    use crate::scenes::stretch::{Stretch, run_stretch};
    use crate::tissue::Relaxed;
    let base = |kd: f64, kv: f64, area: f64, relaxed: Relaxed| {
        let mut s = Stretch::s5(kd, kv, area);
        s.steps = steps;
        s.spec.relaxed = relaxed;
        s.spec.xi_penalty = 1.0;
        s
    };
    let scenes: Vec<(&'static str, Stretch)> = vec![
        ("nodal bars only", base(1.0, 0.0, 0.0, Relaxed::None)),
        ("vertex bars only", base(0.0, 1.0, 0.0, Relaxed::None)),
        ("nodal + vertex bars", base(1.0, 0.1, 0.0, Relaxed::None)),
        ("nodal + vertex + areas", base(1.0, 0.1, 5.0, Relaxed::None)),
        (
            "… + boundary ξ relaxed",
            base(1.0, 0.1, 5.0, Relaxed::TissueBoundary),
        ),
        ("… + every ξ relaxed", base(1.0, 0.1, 5.0, Relaxed::All)),
    ];
    scenes
        .into_iter()
        .map(|(label, scene)| {
            let mut best = f64::INFINITY;
            let mut last = None;
            for _ in 0..repeats.max(1) {
                let t = Instant::now();
                let run = run_stretch(&scene).map_err(|e| format!("{label}: {e}"))?;
                best = best.min(t.elapsed().as_secs_f64());
                last = Some(run);
            }
            let run = last.ok_or_else(|| format!("{label}: no run"))?;
            Ok(EffectTiming {
                label,
                dofs: run.tissue.dofs.len(),
                elements: run.system.model.n_elements(),
                seconds: best,
                iterations: run.steps.iter().map(|s| s.iterations).sum(),
                reaction: run.steps.last().map_or(f64::NAN, |s| s.reaction),
            })
        })
        .collect()
}

/// Runs every benchmark and renders a Markdown report.
pub fn report(quick: bool) -> String {
    let (n, repeats) = if quick { (2_000, 9) } else { (10_000, 25) };
    let mut s = String::new();
    let threads = rayon::current_num_threads();
    let memory = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|m| {
            m.lines()
                .next()
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or("unknown memory".to_string(), |kb| {
            format!("{:.0} GiB of memory", kb / 1048576.0)
        });
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let _ = writeln!(s, "Machine: {cores} cores, {memory}.");
    let _ = writeln!(
        s,
        "{threads} threads available to rayon. Figures are the best of {repeats} sweeps over {n} random local states per element (`ns` per energy + residual + tangent evaluation, written to a local buffer).\n"
    );
    let _ = writeln!(s, "## Element evaluation: hand vs AD\n");
    let _ = writeln!(
        s,
        "| element | local DOFs | hand (ns) | AD (ns) | full AD (ns) | AD / hand | full AD / hand |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|");
    let timings = element_timings(n, repeats);
    for t in &timings {
        let _ = writeln!(
            s,
            "| {} | {:.1} | {:.1} | {:.1} | {:.0} | {:.2} | {:.0} |",
            t.label,
            t.dofs,
            t.hand,
            t.ad,
            t.full_ad,
            t.ad / t.hand,
            t.full_ad / t.hand
        );
    }
    let bar = &timings[0];
    let _ = writeln!(
        s,
        "\nHand-derived nodal bar: {:.1} million evaluations per second on one core.\n",
        1e3 / bar.hand
    );
    let _ = writeln!(
        s,
        "*AD* is the element's own AD path: num-dual differentiates the scalar constitutive function (the bar law `ψ(l)`, the area penalty `ψ(A)`), composed with the exact derivatives of the geometric piece. *Full AD* differentiates the whole energy with one hyper-dual evaluation per DOF pair: the reference the checker compares against.\n"
    );
    let _ = writeln!(
        s,
        "## Cell area by ring size (fixed ξ; stack buffers, no allocation)\n"
    );
    let _ = writeln!(s, "| ring | local DOFs | hand (ns) | AD (ns) | AD / hand |");
    let _ = writeln!(s, "|---:|---:|---:|---:|---:|");
    for (m, d, hand, ad) in cell_area_by_ring(n / 4, repeats) {
        let _ = writeln!(s, "| {m} | {d} | {hand:.0} | {ad:.0} | {:.2} |", ad / hand);
    }
    let _ = writeln!(
        s,
        "\n## The price of each effect (S5 geometry, 81 cells, fixed topology)\n"
    );
    let steps = if quick { 10 } else { 60 };
    let _ = writeln!(
        s,
        "30 % stretch in {steps} steps; best of {} runs. Absent effects build no elements and no DOFs.\n",
        repeats.min(5)
    );
    let _ = writeln!(
        s,
        "| scene | DOFs | elements | wall time (ms) | Newton iterations | final reaction |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|");
    for row in effect_timings(steps, repeats.min(5)) {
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
            Err(e) => writeln!(s, "| {e} | | | | | |"),
        };
    }
    let _ = writeln!(
        s,
        "\n## Assembly of a synthetic hybrid model (pattern reused)\n"
    );
    let _ = writeln!(
        s,
        "Regular triangulated grid: a nodal bar per edge, a vertex bar per interior edge, an area penalty per interior node. Best of {repeats} (pattern: once).\n"
    );
    let _ = writeln!(
        s,
        "| cells | free DOFs | elements | nnz (lower) | model build (s) | pattern + scatter map (s) | values, 1 thread (s) | values, {threads} threads (s) | energy only (s) |"
    );
    let _ = writeln!(s, "|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let sizes: &[usize] = if quick { &[33, 101] } else { &[33, 101, 317] };
    for &m in sizes {
        let a = assembly_timing(m, if m > 200 { 3 } else { repeats });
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
    s
}
