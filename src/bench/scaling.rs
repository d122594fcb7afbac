//! The scaling table: the synthetic hybrid model from 81 to 10⁵ cells, a
//! Newton solve per size, its time per iteration split by stage and the
//! peak memory. Each size runs in a child process of the same binary
//! (`monolayer bench --scaling-size M`, hidden) so that `VmHWM` is that
//! size's own peak.

use super::driver::{Tangent, TimedSystem, best_of, peak_memory, reset_peak_memory};
use monolayer::remodel::{RestPolicy, remesh};
use monolayer::scenes::stretch::{Stretch, grips};
use monolayer::solver::{Factor, LinearOptions, NewtonOptions, Ordering, Threads};
use monolayer::synthetic::hybrid_grid;
use monolayer::system::System;
use monolayer::tissue::Tissue;
use monolayer::tissue::points::perturbed_grid;
use monolayer::topology::Topology;
use monolayer_elements::EvalPath;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The stretch of the scaling solve (fraction of the width, one step).
pub const STRAIN: f64 = 0.01;

/// One size of the scaling table.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ScalingRow {
    /// Squares per side of the grid.
    pub m: usize,
    /// Interior cells.
    pub cells: usize,
    /// Free DOFs.
    pub dofs: usize,
    /// Elements.
    pub elements: usize,
    /// Stored tangent entries (lower triangle).
    pub nnz: usize,
    /// Stored entries of the Cholesky factor.
    pub factor_nnz: usize,
    /// Ordering used.
    pub ordering: String,
    /// Supernodal factor.
    pub supernodal: bool,
    /// Threads of the factorisation and solves.
    #[serde(default)]
    pub threads: usize,
    /// Building the model (s).
    pub build: f64,
    /// Pattern and scatter map (s).
    pub pattern: f64,
    /// Fill-reducing ordering (s; AMD is inside `symbolic`).
    pub ordering_seconds: f64,
    /// Symbolic factorisation (s).
    pub symbolic: f64,
    /// Newton iterations of the solve.
    pub iterations: usize,
    /// Numeric factorisations (more than the iterations when a tangent
    /// needed a diagonal shift).
    pub factorizations: usize,
    /// Wall time of the Newton solve (s).
    pub newton: f64,
    /// Per iteration: residual + tangent assembly (s).
    pub assembly: f64,
    /// Per iteration: numeric factorisation (s).
    pub numeric: f64,
    /// Per iteration: triangular solves (s).
    pub solve: f64,
    /// Per iteration: line search and the rest (s).
    pub other: f64,
    /// Peak resident memory of the process (bytes).
    pub peak_bytes: f64,
    /// Mixed precision: refinement steps over all solves.
    #[serde(default)]
    pub refinements: usize,
    /// One remodelling check of the stretch scene's tissue at this size
    /// (`None`: not measured).
    #[serde(default)]
    pub remodel: Option<RemodelTiming>,
}

/// One remodelling check on the real machinery at a scaling size: the S5
/// tissue on the perturbed `m × m` grid (the same cells as the synthetic
/// model), its nodes stretched affinely by [`STRAIN`] in `x` and jittered by
/// [`REMODEL_JITTER`], re-triangulated and rebuilt — what a remodelled run
/// pays after a step that changed the topology.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RemodelTiming {
    /// Interior cells of the tissue.
    pub cells: usize,
    /// `Tissue::new` (Delaunay, filtering, cells, sets, DOFs) and
    /// `build_model`, once (s).
    pub build: f64,
    /// Re-triangulation of the moved nodes (Delaunay + filtering + cells,
    /// `Topology::build_with_hysteresis` as `remesh` calls it) and
    /// `Topology::diff` against the old topology (s).
    pub retriangulate: f64,
    /// `remesh`: re-triangulation, diff, the new tissue, the state and every
    /// surviving bar's law carried over, the new model (s).
    pub remesh: f64,
    /// `System::new` on the new model with the grips: pattern, scatter map,
    /// ordering, symbolic analysis (s).
    pub system: f64,
    /// `System::rebuilt` instead (what a remodelled run calls): the same
    /// with the previous system's ordering kept — pattern, scatter map and
    /// symbolic analysis only (s).
    pub rebuilt: f64,
    /// `nnz(L)` of the rebuilt system's analysis over `System::new`'s.
    #[serde(default)]
    pub rebuilt_fill: f64,
    /// Whether the rebuilt system kept the (repaired) inherited ordering
    /// rather than falling back to a fresh one.
    #[serde(default)]
    pub rebuilt_inherited: bool,
    /// Nodal bars born + died.
    pub nodal_events: usize,
    /// Vertex bars born + died.
    pub vertex_events: usize,
    /// Peak resident memory of the check alone (bytes; `VmHWM` reset after
    /// the solve was dropped, NaN when the reset is not available).
    pub peak_bytes: f64,
    /// Writing the moved tissue's ParaView frame (`output::write_vtm`,
    /// into the temporary folder): what each step of a run that writes
    /// frames pays at this size (s).
    #[serde(default)]
    pub frame: f64,
    /// The frame's files (bytes).
    #[serde(default)]
    pub frame_bytes: f64,
}

impl RemodelTiming {
    /// A whole remodelling step without a map: `remesh` + `System::new`.
    pub fn full(&self) -> f64 {
        self.remesh + self.system
    }

    /// The same with the ordering kept: `remesh` + `System::rebuilt`.
    pub fn full_rebuilt(&self) -> f64 {
        self.remesh + self.rebuilt
    }
}

/// Amplitude of the seeded random displacement added to the stretch of a
/// remodelling check (cell spacing 1): it flips the nearly cocircular
/// quads of the perturbed grid at every size, as a step's non-affine motion
/// does.
pub const REMODEL_JITTER: f64 = 0.01;

/// Times one remodelling check of the S5 tissue on the perturbed `m × m`
/// grid (see [`RemodelTiming`]), best of `repeats`.
pub fn remodel_timing(m: usize, repeats: usize) -> Result<RemodelTiming, String> {
    let mut scene = Stretch::s5(1.0, 0.1, 5.0);
    scene.grid = m;
    scene.validate().map_err(|e| e.to_string())?;
    let t = Instant::now();
    let mut tissue = Tissue::new(
        perturbed_grid(m, scene.amplitude, scene.seed),
        scene.spec.clone(),
    )
    .map_err(|e| e.to_string())?;
    let model = tissue.build_model().map_err(|e| e.to_string())?;
    let build = t.elapsed().as_secs_f64();
    // the nodes stretched by STRAIN in x about the left edge, and moved by
    // a seeded jitter of REMODEL_JITTER (a step's non-affine part)
    let mut u = tissue.initial_state();
    let n = tissue.nodes.len();
    let x_min = tissue
        .nodes
        .iter()
        .map(|p| p[0])
        .fold(f64::INFINITY, f64::min);
    let mut rng = StdRng::seed_from_u64(scene.seed + 1);
    for i in 0..n {
        let (x, y) = (tissue.dofs.node(i, 0), tissue.dofs.node(i, 1));
        u[x] = x_min
            + (1.0 + STRAIN) * (u[x] - x_min)
            + rng.random_range(-REMODEL_JITTER..REMODEL_JITTER);
        u[y] += rng.random_range(-REMODEL_JITTER..REMODEL_JITTER);
    }
    let positions: Vec<[f64; 2]> = (0..n).map(|i| tissue.node_position(&u, i)).collect();
    let (retriangulate, events) = best_of(repeats, || {
        Topology::build_with_hysteresis(
            &tissue.topology,
            &positions,
            tissue.spec.tol_r,
            tissue.spec.flip_hysteresis,
        )
        .map(|topology| tissue.topology.diff(&topology).events())
        .map_err(|e| e.to_string())
    });
    events?;
    // the system the step was solved on (its ordering is what a remodelled
    // run's rebuild inherits)
    let mut previous = System::new(model, grips(&scene, &tissue).0).map_err(|e| e.to_string())?;
    let (mut remesh_seconds, mut system_seconds) = (f64::INFINITY, f64::INFINITY);
    let mut rebuilt_seconds = f64::INFINITY;
    let (mut rebuilt_fill, mut rebuilt_inherited) = (f64::NAN, false);
    let (mut nodal_events, mut vertex_events) = (0, 0);
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let r = remesh(&tissue, previous.model(), &u, RestPolicy::Refresh)
            .map_err(|e| e.to_string())?
            .ok_or_else(|| {
                format!(
                    "m = {m}: a {} % stretch and a {REMODEL_JITTER} jitter changed no edge",
                    STRAIN * 100.0
                )
            })?;
        remesh_seconds = remesh_seconds.min(t.elapsed().as_secs_f64());
        (nodal_events, vertex_events) = (r.nodal_events, r.vertex_events);
        let t = Instant::now();
        let (constraints, _, _) = grips(&scene, &r.tissue);
        let system = System::new(r.model, constraints).map_err(|e| e.to_string())?;
        system_seconds = system_seconds.min(t.elapsed().as_secs_f64());
        let fresh_fill = system.linear().stats().factor_nnz as f64;
        drop(system);
        // the same remodelling again, rebuilt on the previous ordering and
        // in its factor's storage, as a remodelled run does
        let r = remesh(&tissue, previous.model(), &u, RestPolicy::Refresh)
            .map_err(|e| e.to_string())?
            .ok_or("the second remesh changed no edge")?;
        let t = Instant::now();
        let (constraints, _, _) = grips(&scene, &r.tissue);
        let storage = previous.take_factor_storage();
        let mut system = System::rebuilt_in(r.model, constraints, &previous, storage)
            .map_err(|e| e.to_string())?;
        rebuilt_seconds = rebuilt_seconds.min(t.elapsed().as_secs_f64());
        let stats = system.linear().stats();
        rebuilt_fill = stats.factor_nnz as f64 / fresh_fill;
        rebuilt_inherited = stats.inherited;
        previous.give_factor_storage(system.take_factor_storage());
    }
    let (frame, frame_bytes) = frame_timing(&tissue, previous.model(), &u, repeats)?;
    Ok(RemodelTiming {
        cells: tissue.topology.cells().len(),
        build,
        retriangulate,
        remesh: remesh_seconds,
        system: system_seconds,
        rebuilt: rebuilt_seconds,
        rebuilt_fill,
        rebuilt_inherited,
        nodal_events,
        vertex_events,
        peak_bytes: peak_memory().unwrap_or(f64::NAN),
        frame,
        frame_bytes,
    })
}

/// Writes the frame of `tissue` at state `u` into a temporary folder, best
/// of `repeats`: the seconds and the bytes written.
fn frame_timing(
    tissue: &Tissue,
    model: &monolayer::model::Model,
    u: &[f64],
    repeats: usize,
) -> Result<(f64, f64), String> {
    let dir = std::env::temp_dir().join(format!("monolayer-bench-frame-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let frame = tissue.frame(model, u, 1.0);
    let vtm = dir.join("frame.vtm");
    let (seconds, written) = best_of(repeats, || monolayer::output::write_vtm(&vtm, &frame));
    let bytes = written.map_err(|e| e.to_string()).map(|pieces| {
        std::iter::once(vtm.clone())
            .chain(
                pieces
                    .iter()
                    .map(|p| monolayer::output::piece_file(&vtm, p)),
            )
            .filter_map(|f| std::fs::metadata(f).ok())
            .map(|m| m.len() as f64)
            .sum()
    });
    let _ = std::fs::remove_dir_all(&dir);
    Ok((seconds, bytes?))
}

impl ScalingRow {
    /// Wall time per Newton iteration (s).
    pub fn per_iteration(&self) -> f64 {
        self.newton / self.iterations.max(1) as f64
    }
}

/// Parses an ordering name (`auto`, `amd`, `nd`).
pub fn parse_ordering(s: &str) -> Option<Ordering> {
    match s {
        "auto" => Some(Ordering::Auto),
        "amd" => Some(Ordering::Amd),
        "nd" => Some(Ordering::NestedDissection),
        _ => None,
    }
}

/// Parses a factor name (`auto`, `supernodal`, `simplicial`).
pub fn parse_factor(s: &str) -> Option<Factor> {
    match s {
        "auto" => Some(Factor::Auto),
        "supernodal" => Some(Factor::Supernodal),
        "simplicial" => Some(Factor::Simplicial),
        _ => None,
    }
}

/// Parses the factorisation's threads (`auto`, `one`, `pool`).
pub fn parse_threads(s: &str) -> Option<Threads> {
    match s {
        "auto" => Some(Threads::Auto),
        "one" => Some(Threads::One),
        "pool" => Some(Threads::Pool),
        _ => None,
    }
}

/// A kept factorisation is refreshed when the residual shrinks by less
/// than this factor in one iteration.
pub const REUSE_CONTRACTION: f64 = 0.25;

/// Stretches the `m × m` synthetic grid by [`STRAIN`] and solves it in
/// this process: full Newton, or with `reuse` modified Newton ([`NewtonOptions::keep_factorization`] =
/// [`REUSE_CONTRACTION`]);
/// with `remodel`, then (the solve dropped, the peak memory recorded) one
/// remodelling check at the same size ([`remodel_timing`]).
pub fn scaling_row_with(
    m: usize,
    options: LinearOptions,
    reuse: bool,
    remodel: bool,
) -> Result<ScalingRow, String> {
    let nodes = m.checked_add(1).and_then(|a| a.checked_mul(a));
    if m < 2 || nodes.is_none_or(|n| n > monolayer::scenes::stretch::MAX_GRID_NODES) {
        return Err(format!(
            "scaling size m = {m}: ≥ 2 squares per side, at most {} nodes",
            monolayer::scenes::stretch::MAX_GRID_NODES
        ));
    }
    let t = Instant::now();
    let (model, mut u, constraints) =
        hybrid_grid(m, STRAIN * m as f64).map_err(|e| e.to_string())?;
    let build = t.elapsed().as_secs_f64();
    let elements = model.n_elements();
    let mut sys = TimedSystem::new(model, &constraints, options)?;
    let stats = sys.linear.stats();
    let newton = NewtonOptions {
        tolerances: monolayer::solver::Tolerances::absolute(1e-8),
        ..NewtonOptions::default()
    };
    let newton = if reuse {
        NewtonOptions {
            keep_factorization: Some(REUSE_CONTRACTION),
            max_iterations: 200,
            ..newton
        }
    } else {
        newton
    };
    let s = sys
        .solve(&mut u, &newton, Tangent::Elements(EvalPath::Fast))
        .map_err(|e| e.to_string())?;
    let it = s.report.iterations.max(1) as f64;
    // the modified Newton's residual-only evaluations count as assembly
    let (assembly, numeric, solve) = (
        (s.split.assembly + if reuse { s.split.line_search } else { 0.0 }) / it,
        s.linear.factor_seconds / it,
        s.linear.solve_seconds / it,
    );
    let mut row = ScalingRow {
        m,
        cells: (m - 1) * (m - 1),
        dofs: stats.n,
        elements,
        nnz: stats.nnz,
        factor_nnz: stats.factor_nnz,
        ordering: format!("{:?}", stats.ordering),
        supernodal: stats.supernodal,
        threads: stats.threads,
        build,
        pattern: sys.pattern_seconds,
        ordering_seconds: stats.ordering_seconds,
        symbolic: stats.symbolic_seconds,
        iterations: s.report.iterations,
        factorizations: s.linear.factorizations,
        newton: s.seconds,
        assembly,
        numeric,
        solve,
        other: s.seconds / it - assembly - numeric - solve,
        peak_bytes: peak_memory().unwrap_or(f64::NAN),
        refinements: s.linear.refinements,
        remodel: None,
    };
    if remodel {
        drop((sys, u));
        let peak = reset_peak_memory();
        let mut timing = remodel_timing(m, if row.cells < 20_000 { 5 } else { 1 })?;
        if !peak {
            timing.peak_bytes = f64::NAN;
        }
        row.remodel = Some(timing);
    }
    Ok(row)
}

/// Runs [`scaling_row`] in a child process of this binary (its own peak
/// memory); falls back to this process when the binary cannot be re-run.
pub fn scaling_row_isolated(
    m: usize,
    ordering: &str,
    factor: &str,
    reuse: bool,
    mixed: bool,
    remodel: bool,
) -> Result<ScalingRow, String> {
    let mut cmd = std::process::Command::new(child_exe()?);
    cmd.args([
        "bench",
        "--scaling-size",
        &m.to_string(),
        "--ordering",
        ordering,
        "--factor",
        factor,
    ]);
    if reuse {
        cmd.arg("--reuse-factorization");
    }
    if mixed {
        cmd.arg("--mixed-precision");
    }
    if remodel {
        cmd.arg("--remodel-check");
    }
    child_json(cmd, &format!("m = {m}"))
}

/// Runs `cmd` (a child of this binary) and reads the JSON line it prints
/// last; an error names the child (`what`) and carries its stderr.
pub fn child_json<T: serde::de::DeserializeOwned>(
    mut cmd: std::process::Command,
    what: &str,
) -> Result<T, String> {
    let out = cmd.output().map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(format!(
            "child for {what} failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .ok_or("no JSON from the child")?;
    serde_json::from_str(line).map_err(|e| e.to_string())
}

static CHILD_EXE: std::sync::OnceLock<Result<std::path::PathBuf, String>> =
    std::sync::OnceLock::new();

/// The binary the children run: a private copy of this one, made on the
/// first call (the shared target folder may be rebuilt, and the running
/// binary replaced, while the benchmark runs).
pub fn child_exe() -> Result<std::path::PathBuf, String> {
    CHILD_EXE
        .get_or_init(|| {
            let exe = std::env::current_exe().map_err(|e| e.to_string())?;
            let copy = std::env::temp_dir().join(format!("monolayer-bench-{}", std::process::id()));
            match std::fs::copy(&exe, &copy) {
                Ok(_) => Ok(copy),
                Err(_) => Ok(exe),
            }
        })
        .clone()
}

/// Removes the private copy made by [`child_exe`], if any.
pub fn remove_child_exe() {
    if let Some(Ok(p)) = CHILD_EXE.get()
        && p.file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("monolayer-bench-"))
    {
        let _ = std::fs::remove_file(p);
    }
}

/// Least-squares slope of `log y` against `log x`.
pub fn growth_exponent(points: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return f64::NAN;
    }
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_sizes_are_errors() {
        for m in [0, 1, 2001] {
            assert!(scaling_row_with(m, LinearOptions::default(), false, true).is_err());
        }
    }

    #[test]
    fn a_remodelling_check_changes_the_topology_and_keeps_the_cells() {
        let t = remodel_timing(10, 1).unwrap();
        assert_eq!(t.cells, 81);
        assert!(t.nodal_events > 0 && t.vertex_events > 0);
        // times only measured, not compared: one run on a noisy machine
        // (and `remesh` repairs the old triangulation where the column
        // re-triangulates from scratch)
        assert!(t.retriangulate > 0.0 && t.full().is_finite() && t.full() > 0.0);
        assert!(t.rebuilt.is_finite() && t.rebuilt > 0.0);
    }

    #[test]
    fn a_small_row_carries_its_remodelling_check() {
        let row = scaling_row_with(10, LinearOptions::default(), false, true).unwrap();
        assert_eq!(row.cells, 81);
        assert!(row.iterations > 0);
        assert!(
            row.remodel
                .as_ref()
                .is_some_and(|t| t.cells == row.cells && t.frame > 0.0)
        );
        // a frame of ~0.8 kB per cell at scale (the disk estimate counts
        // 1 kB per node; a small tissue pays more for the XML around arrays)
        let bytes = row.remodel.as_ref().unwrap().frame_bytes / row.cells as f64;
        assert!((300.0..3000.0).contains(&bytes), "{bytes} bytes per cell");
        let plain = scaling_row_with(10, LinearOptions::default(), false, false).unwrap();
        assert!(plain.remodel.is_none());
    }
}
