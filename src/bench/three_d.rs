//! The 3D systems' costs (MODEL.md §13): the tetrahedralisation with its
//! filter, Newton on an aggregate, the MLLE embedding, the soft-mode
//! penalty.

use super::driver::{best_of, peak_memory, reset_peak_memory};
use super::{Plan, Table};
use monolayer::aggregate::{Aggregate, AggregateSpec, perturbed_lattice};
use monolayer::dofs::Constraints;
use monolayer::elements::NodalLoad3;
use monolayer::model::ElementSet;
use monolayer::scenes::pull::S3Material;
use monolayer::scenes::stretch::{Stretch, grips};
use monolayer::solver::{ModePenalty, NewtonOptions};
use monolayer::system::System;
use monolayer::tissue::Tissue;
use monolayer::tissue::points::rectangle_grid;
use monolayer::topology::mlle::{MlleOptions, Normalisation, mlle};
use monolayer::topology::tetra::{DEFAULT_TOL_Q, Tetrahedra};
use std::fmt::Write as _;
use std::time::Instant;

/// The side of a cubic lattice of about `n` points.
fn side(n: usize) -> usize {
    (n as f64).cbrt().round() as usize
}

pub(super) fn section_3d(s: &mut String, plan: &Plan, tag: &str) {
    let _ = writeln!(
        s,
        "\n## 9. Three dimensions: tetrahedralisation, aggregates, embeddings, the mode penalty\n"
    );
    // (a) the tetrahedralisation
    let sizes: &[usize] = if plan.quick {
        &[1000, 8000]
    } else {
        &[1000, 10_000, 100_000]
    };
    let _ = writeln!(
        s,
        "{tag}\n**(a) 3D Delaunay + hull filter** (exact Bowyer–Watson on Shewchuk's predicates, BRIO order; the filter on `q = 3r/R < {DEFAULT_TOL_Q}`) on perturbed cubic lattices (amplitude 0.1 — nearly cospherical points), and the exact unchanged-topology test of a remodelling step (`is_still_delaunay`, after moving every point by 10⁻³). Best of 3 (1 at 10⁵). The alternative evaluated — Qhull through the `qhull` crate — and its figures are in docs/DELAUNAY3D.md (its evaluation program: `benches/delaunay3d-eval`, kept out of the workspace so that no user builds Qhull's C).\n"
    );
    let table = Table::new(
        s,
        &[
            "points",
            "tetrahedra kept",
            "build + filter (ms)",
            "µs per point",
            "unchanged test (ms)",
            "test / build",
        ],
        "rrrrrr",
    );
    for &n in sizes {
        let m = side(n);
        let p = perturbed_lattice(m, m, m, 0.1, 7);
        let repeats = if p.len() > 50_000 { 1 } else { 3 };
        let (build, tets) = best_of(repeats, || Tetrahedra::build(&p, DEFAULT_TOL_Q));
        let Ok(tets) = tets else {
            let _ = table.error(s, format_args!("{n} points: {:?}", tets.err()));
            continue;
        };
        let moved: Vec<[f64; 3]> = p.iter().map(|q| q.map(|c| c * (1.0 + 1e-3))).collect();
        let (test, same) = best_of(repeats, || tets.is_still_delaunay(&moved));
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} | {:.2} | {:.1} {} | {:.2} |",
            p.len(),
            tets.tetrahedra().len(),
            1e3 * build,
            1e6 * build / p.len() as f64,
            1e3 * test,
            if same { "(unchanged)" } else { "(changed)" },
            test / build
        );
    }

    // (b) Newton on an aggregate
    let sizes: &[usize] = if plan.quick {
        &[1000, 8000]
    } else {
        &[10_000, 100_000]
    };
    let _ = writeln!(
        s,
        "\n**(b) Newton on a 3D aggregate** (elastic nodal bars on the filtered tetrahedralisation of a perturbed lattice, the `x = 0` face clamped, a total force of 1 % of `k` × face area on the opposite face, default options: the relative test). The 3D pattern is denser than the plane's (about 14 neighbours per node against 6): `nnz(L)` and the peak memory of the solve are reported.\n"
    );
    let table = Table::new(
        s,
        &[
            "nodes",
            "bars",
            "DOFs",
            "Newton iterations",
            "time per iteration (s)",
            "nnz(K)",
            "nnz(L)",
            "nnz(L)/DOF",
            "peak memory (MB)",
        ],
        "rrrrrrrrr",
    );
    for &n in sizes {
        match aggregate_newton(side(n)) {
            Ok(r) => {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {:.3} | {} | {} | {:.0} | {:.0} |",
                    r.nodes,
                    r.bars,
                    r.dofs,
                    r.iterations,
                    r.seconds / r.iterations.max(1) as f64,
                    r.nnz,
                    r.factor_nnz,
                    r.factor_nnz as f64 / r.dofs as f64,
                    r.peak / 1e6
                );
            }
            Err(e) => {
                let _ = table.error(s, format_args!("{n} nodes: {e}"));
            }
        }
    }

    // (c) MLLE
    let sizes: &[(usize, usize)] = if plan.quick {
        &[(30, 30), (60, 60)]
    } else {
        &[(30, 30), (100, 100), (200, 200)]
    };
    let _ = writeln!(
        s,
        "\n**(c) The MLLE embedding** (`k = 8`, neighbour-distance normalisation) of a perturbed grid on a half-cylinder, the solver chosen by size (dense eigen-decomposition up to 48 points, sparse shift-invert subspace iteration above).\n"
    );
    let table = Table::new(s, &["points", "MLLE (ms)", "µs per point"], "rrr");
    for &(nx, ny) in sizes {
        let points: Vec<[f64; 3]> = rectangle_grid(nx, ny, 0.1, 2)
            .iter()
            .map(|&p| monolayer::scenes::stretch::Surface::HalfCylinder.place(p, ny as f64))
            .collect();
        let options = MlleOptions {
            normalisation: Normalisation::NeighbourDistances,
            ..MlleOptions::default()
        };
        let repeats = if points.len() > 20_000 { 1 } else { 3 };
        let (t, out) = best_of(repeats, || mlle(&points, 8, &options));
        let _ = match out {
            Ok(_) => writeln!(
                s,
                "| {} | {:.1} | {:.1} |",
                points.len(),
                1e3 * t,
                1e6 * t / points.len() as f64
            ),
            Err(e) => table.error(s, format_args!("{} points: {e}", points.len())),
        };
    }

    // (d) the mode penalty
    let _ = writeln!(
        s,
        "\n**(d) The soft-mode penalty per solve** — S4's first load step (132 nodes on the half-cylinder, M1, 396 DOFs): the plain solve (its singular tangent factorised with a diagonal shift) against the penalised one (the modes of the tangent at the step's start by shift-invert subspace iteration, then Newton with CG on `K + p VVᵀ`), best of 5.\n"
    );
    let _ = Table::new(
        s,
        &[
            "solve",
            "wall time (ms)",
            "Newton iterations",
            "soft modes",
            "linear solves of the eigen-solve",
            "CG iterations",
        ],
        "lrrrrr",
    );
    match penalty_costs() {
        Ok(rows) => {
            for r in rows {
                let _ = writeln!(s, "{r}");
            }
        }
        Err(e) => {
            let _ = writeln!(s, "| {e} | | | | | |");
        }
    }
}

struct AggregateRow {
    nodes: usize,
    bars: usize,
    dofs: usize,
    iterations: usize,
    seconds: f64,
    nnz: usize,
    factor_nnz: usize,
    peak: f64,
}

fn aggregate_newton(m: usize) -> Result<AggregateRow, Box<dyn std::error::Error>> {
    let mut body = Aggregate::new(
        perturbed_lattice(m, m, m, 0.1, 11),
        AggregateSpec::default(),
    )?;
    let u0 = body.initial_state();
    let mut model = body.build_model_at(&u0)?;
    let (clamped, loaded) = (body.face(0, true, 0.5), body.face(0, false, 0.5));
    let force = 0.01 * ((m - 1) * (m - 1)) as f64 / loaded.len() as f64;
    let mut loads = ElementSet::on("loads", &body.dofs);
    for &i in &loaded {
        loads.push_nodes(NodalLoad3::new([force, 0.0, 0.0]), &body.dofs, &[i], &[])?;
    }
    model.add(loads)?;
    let mut constraints = Constraints::new(&body.dofs);
    clamped.iter().for_each(|&i| constraints.fix_node(i));
    let _ = reset_peak_memory();
    let mut system = System::new(model, constraints)?;
    let mut u = u0;
    let started = Instant::now();
    let report = system.solve(&mut u, &NewtonOptions::default(), &mut ())?;
    let seconds = started.elapsed().as_secs_f64();
    let stats = system.linear().stats();
    Ok(AggregateRow {
        nodes: body.nodes.len(),
        bars: body.tetrahedra.edges().len(),
        dofs: stats.n,
        iterations: report.iterations,
        seconds,
        nnz: stats.nnz,
        factor_nnz: stats.factor_nnz,
        peak: peak_memory().unwrap_or(f64::NAN),
    })
}

fn penalty_costs() -> Result<Vec<String>, Box<dyn std::error::Error>> {
    let scene = Stretch::s4(S3Material::Elastic, None);
    let nodes: Vec<[f64; 3]> = rectangle_grid(11, 10, scene.amplitude, scene.seed)
        .iter()
        .map(|&p| scene.surface.place(p, 10.0))
        .collect();
    let mut tissue = Tissue::<3>::new(nodes, scene.spec.clone())?;
    let model = tissue.build_model()?;
    let (constraints, moved, _) = grips(&scene, &tissue);
    let mut system = System::new(model, constraints)?;
    let mut start = tissue.initial_state();
    for &i in &moved {
        start[tissue.dofs.node(i, 0)] += 0.2;
    }
    let options = NewtonOptions::source();
    let (plain_t, plain) = best_of(5, || {
        let mut u = start.clone();
        system.solve(&mut u, &options, &mut ())
    });
    let (pen_t, pen) = best_of(5, || {
        let mut u = start.clone();
        system.solve_penalised(&mut u, &options, &ModePenalty::default(), &mut ())
    });
    let (plain, pen) = (plain?, pen?);
    Ok(vec![
        format!(
            "| plain (shifted) | {:.1} | {} | — | — | — |",
            1e3 * plain_t,
            plain.iterations
        ),
        format!(
            "| penalised | {:.1} | {} | {} | {} | {} |",
            1e3 * pen_t,
            pen.newton.iterations,
            pen.modes.len(),
            pen.modes.solves,
            pen.cg_iterations
        ),
    ])
}
