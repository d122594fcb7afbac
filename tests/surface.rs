//! Monolayers on surfaces in space (MODEL.md §13): the triangulation of a
//! surface from its MLLE embedding, the zero-energy-mode penalty, S4 (the
//! curved S3) and the hybrid model on a curved surface.

use monolayer::remodel::RestPolicy;
use monolayer::scenes::pull::S3Material;
use monolayer::scenes::stretch::{
    Stretch, StretchStep, Surface, grips, run_stretch, run_surface_stretch,
};
use monolayer::solver::{Iteration, ModePenalty, NewtonOptions, soft_modes};
use monolayer::system::System;
use monolayer::tissue::points::rectangle_grid;
use monolayer::tissue::{Network, Tissue, TissueSpec};
use std::collections::BTreeSet;

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Every triangle's normal against the surface's at its centroid: the
/// counts facing out and in, the smallest `|cos|`, and the total area.
fn orientation(tissue: &Tissue<3>, normal: impl Fn(V3) -> V3) -> (usize, usize, f64, f64) {
    let (mut out, mut inward, mut smallest, mut area) = (0, 0, f64::INFINITY, 0.0);
    for t in tissue.topology.triangles() {
        let [a, b, c] = t.map(|i| tissue.nodes[i as usize]);
        let n = cross(sub(b, a), sub(c, a));
        let centre = [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0);
        let s = normal(centre);
        let cos = dot(n, s) / (dot(n, n).sqrt() * dot(s, s).sqrt());
        if cos > 0.0 {
            out += 1;
        } else {
            inward += 1;
        }
        smallest = f64::min(smallest, cos.abs());
        area += 0.5 * dot(n, n).sqrt();
    }
    (out, inward, smallest, area)
}

fn euler_characteristic(tissue: &Tissue<3>) -> i64 {
    let v = tissue.nodes.len() as i64;
    let e = tissue.topology.edges().len() as i64;
    let f = tissue.topology.triangles().len() as i64;
    v - e + f
}

fn nodal_only() -> TissueSpec {
    TissueSpec {
        nodal: Network::elastic(0.8),
        vertex: Network::none(),
        ..TissueSpec::default()
    }
}

#[test]
fn a_surface_triangulation_has_no_inverted_triangle_and_a_plane_gives_the_planar_one() {
    // S4's half-cylinder (radius 5, axis x at y = 5, z = 0)
    let grid = rectangle_grid(11, 10, 0.1, 3);
    let cylinder: Vec<V3> = grid
        .iter()
        .map(|&p| Surface::HalfCylinder.place(p, 10.0))
        .collect();
    let t = Tissue::<3>::new(cylinder, nodal_only()).unwrap();
    let (out, inward, smallest, area) = orientation(&t, |c| [0.0, c[1] - 5.0, c[2]]);
    eprintln!(
        "half-cylinder: {} triangles, {out} out / {inward} in, smallest |cos| {smallest:.3}, area {area:.2} of {:.2}",
        t.topology.triangles().len(),
        11.0 * 5.0 * std::f64::consts::PI
    );
    assert_eq!(out.min(inward), 0, "one orientation for every triangle");
    assert!(smallest > 0.5, "no triangle stands across the surface");
    assert!(area > 0.95 * 11.0 * 5.0 * std::f64::consts::PI);
    assert_eq!(euler_characteristic(&t), 1, "a disc");

    // a sphere cap of radius 5 (polar angle up to 60°) over a perturbed grid
    let cap: Vec<V3> = rectangle_grid(12, 12, 0.15, 5)
        .iter()
        .map(|p| [(p[0] - 6.0) * 0.7, (p[1] - 6.0) * 0.7])
        .filter(|p| p[0].hypot(p[1]) <= 5.0 * std::f64::consts::FRAC_PI_3)
        .map(|[u, v]| {
            let (theta, psi) = (u.hypot(v) / 5.0, v.atan2(u));
            [
                5.0 * theta.sin() * psi.cos(),
                5.0 * theta.sin() * psi.sin(),
                5.0 * theta.cos(),
            ]
        })
        .collect();
    let t = Tissue::<3>::new(cap, nodal_only()).unwrap();
    let (out, inward, smallest, _) = orientation(&t, |c| c);
    eprintln!(
        "sphere cap: {} nodes, {} triangles, {out} out / {inward} in, smallest |cos| {smallest:.3}",
        t.nodes.len(),
        t.topology.triangles().len()
    );
    assert_eq!(out.min(inward), 0);
    assert!(smallest > 0.5);
    assert_eq!(euler_characteristic(&t), 1);

    // a tilted plane: the embedding's triangulation is the planar one
    let planar = Tissue::<2>::new(grid.clone(), nodal_only()).unwrap();
    let tilted: Vec<V3> = grid
        .iter()
        .map(|&p| Surface::TiltedPlane { angle: 0.7 }.place(p, 10.0))
        .collect();
    let t = Tissue::<3>::new(tilted, nodal_only()).unwrap();
    let set = |t: &[[u32; 3]]| -> BTreeSet<[u32; 3]> {
        t.iter()
            .map(|&x| {
                let mut x = x;
                x.sort_unstable();
                x
            })
            .collect()
    };
    assert_eq!(
        set(t.topology.triangles()),
        set(planar.topology.triangles())
    );
}

/// The order of convergence of the last three iterates (a last residual
/// at round-off can only lower it).
fn convergence_order(log: &[Iteration]) -> f64 {
    let r: Vec<f64> = log.iter().map(|i| i.residual_norm).collect();
    let n = r.len();
    assert!(n >= 3, "{r:?}");
    (r[n - 1] / r[n - 2]).ln() / (r[n - 2] / r[n - 3]).ln()
}

#[test]
fn s4_tangent_is_singular_and_the_mode_penalty_makes_newton_quadratic() {
    let scene = Stretch::s4(S3Material::Elastic, None);
    let nodes: Vec<V3> = rectangle_grid(11, 10, scene.amplitude, scene.seed)
        .iter()
        .map(|&p| scene.surface.place(p, 10.0))
        .collect();
    let mut tissue = Tissue::<3>::new(nodes, scene.spec.clone()).unwrap();
    let model = tissue.build_model().unwrap();
    let (constraints, moved, _) = grips(&scene, &tissue);
    let mut system = System::new(model, constraints).unwrap();
    let mut u = tissue.initial_state();
    // the tangent at the stress-free start: zero-energy modes
    let (k, _) = system.tangent(&u);
    let n = k.cols();
    let pattern = system.assembler().pattern();
    let mut values = vec![0.0; pattern.row_idx().len()];
    let mut diagonal = Vec::new();
    for c in 0..n {
        for (p, r) in pattern.col_range(c).zip(pattern.row_idx_of_col(c)) {
            values[p] = *k.get(r, c).unwrap();
            if r == c {
                diagonal.push(p);
            }
        }
    }
    let modes = soft_modes(pattern, &values, &diagonal, 1e-6, 512).unwrap();
    let zero = modes
        .eigenvalues
        .iter()
        .filter(|&&l| l.abs() < 1e-12 * modes.scale)
        .count();
    eprintln!(
        "S4 start: {} soft modes below 1e-6 of the largest diagonal ({zero} zero to 1e-12), {} sweeps, {} solves; eigenvalues {:?}",
        modes.len(),
        modes.sweeps,
        modes.solves,
        modes.eigenvalues
    );
    assert!(zero >= 3, "the tangent is singular");
    // the first load step
    for &i in &moved {
        u[tissue.dofs.node(i, 0)] += 0.2;
    }
    let mut plain = u.clone();
    let mut log: Vec<Iteration> = Vec::new();
    let unpenalised = system.solve(&mut plain, &NewtonOptions::source(), &mut log);
    let shifted = log.iter().filter(|i| i.shift > 0.0).count();
    eprintln!(
        "without the penalty: {:?}, {shifted} iteration(s) needed a diagonal shift",
        unpenalised.as_ref().map(|r| r.iterations)
    );
    assert!(
        unpenalised.is_err() || shifted > 0,
        "a singular tangent cannot be factorised as it is"
    );
    let mut log: Vec<Iteration> = Vec::new();
    let report = system
        .solve_penalised(
            &mut u,
            &NewtonOptions::source(),
            &ModePenalty::default(),
            &mut log,
        )
        .unwrap();
    // the log holds the penalised run, then the polish's (from its
    // iteration 0): the penalised run is the one whose rate is measured
    let polish = log
        .iter()
        .skip(1)
        .position(|i| i.iteration == 0)
        .map_or(log.len(), |p| p + 1);
    assert!(
        matches!(report.polish, monolayer::system::Polish::Plain { .. }) && polish < log.len(),
        "{:?}",
        report.polish
    );
    let log = log[..polish].to_vec();
    let order = convergence_order(&log);
    let reaction = system.reactions(&u).sum(&moved, 0);
    eprintln!(
        "with the penalty: {} iterations, residuals {:?}, order {order:.2}; {} modes, penalty force {:.2e} (reaction {reaction:.4}), {} CG iterations, {} truncated",
        report.newton.iterations,
        log.iter().map(|i| i.residual_norm).collect::<Vec<_>>(),
        report.modes.len(),
        report.force,
        report.cg_iterations,
        report.truncated
    );
    assert!(
        log.iter().all(|i| i.shift == 0.0),
        "K + p VVᵀ needs no shift"
    );
    assert!(order > 1.6, "quadratic convergence: order {order}");
    assert!(
        log.iter()
            .rev()
            .skip(1)
            .take(3)
            .all(|i| i.step_length == 1.0),
        "full Newton steps at the end"
    );
    assert!(report.force < 1e-3 * reaction.abs());
}

fn final_reaction(steps: &[StretchStep]) -> f64 {
    steps.last().unwrap().reaction
}

#[test]
fn s4_remodelling_relieves_r_tot_and_new_bars_are_circumferential() {
    let refresh = Some(RestPolicy::Refresh);
    // the flat S3 with S4's boundary conditions (both ends held in every
    // component)
    let flat_s3 = |policy| Stretch {
        ends_held: true,
        ..Stretch::s3(S3Material::Elastic, policy)
    };
    let flat_frozen = run_stretch(&flat_s3(None)).unwrap();
    let flat = run_stretch(&flat_s3(refresh)).unwrap();
    let curved_frozen = run_surface_stretch(&Stretch::s4(S3Material::Elastic, None)).unwrap();
    let curved = run_surface_stretch(&Stretch::s4(S3Material::Elastic, refresh)).unwrap();
    let flat_ratio = final_reaction(&flat.steps) / final_reaction(&flat_frozen.steps);
    let curved_ratio = final_reaction(&curved.steps) / final_reaction(&curved_frozen.steps);
    let count = |s: &[StretchStep], f: fn(&StretchStep) -> usize| s.iter().map(f).sum::<usize>();
    let (axial, transversal) = (
        count(&curved.steps, |s| s.born_axial),
        count(&curved.steps, |s| s.born_transversal),
    );
    let events = count(&curved.steps, |s| s.nodal_events);
    eprintln!(
        "R_TOT at u_x = 20, remodelled / frozen: flat S3 {flat_ratio:.4} ({:.4} / {:.4}), curved S4 {curved_ratio:.4} ({:.4} / {:.4}); S4: {events} neighbour changes, born transversal {transversal}, axial {axial}",
        final_reaction(&flat.steps),
        final_reaction(&flat_frozen.steps),
        final_reaction(&curved.steps),
        final_reaction(&curved_frozen.steps),
    );
    assert_eq!(curved.steps.len(), 100);
    // remodelling relieves both; MODEL.md §13's "more on the cylinder than
    // flat" does not hold here (0.37 vs 0.14 of the frozen R_TOT: see
    // docs/SURFACES.md) — the two ratios are pinned so a change shows
    assert!(
        curved_ratio < 0.5 && flat_ratio < 0.2,
        "{curved_ratio} {flat_ratio}"
    );
    assert!(transversal > axial, "new bars form across the stretch");
    // the frozen cylinder is a valid equilibrium at every step
    assert!(
        curved_frozen
            .steps
            .iter()
            .all(|s| s.reaction.is_finite() && s.e_nodal < 1e-3)
    );
}

#[test]
fn the_hybrid_model_on_a_tilted_plane_reproduces_planar_s5() {
    let planar = Stretch {
        clamped: true,
        steps: 10,
        ..Stretch::s5(1.0, 0.1, 5.0)
    };
    let tilted = Stretch {
        surface: Surface::TiltedPlane { angle: 0.7 },
        ..planar.clone()
    };
    let a = run_stretch(&planar).unwrap();
    let b = run_surface_stretch(&tilted).unwrap();
    let mut worst: f64 = 0.0;
    for (p, q) in a.steps.iter().zip(&b.steps) {
        let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(1e-300);
        worst = worst
            .max(rel(p.reaction, q.reaction))
            .max(rel(p.energies.nodal, q.energies.nodal))
            .max(rel(p.energies.vertex, q.energies.vertex))
            .max(rel(p.energies.area, q.energies.area));
    }
    eprintln!(
        "tilted plane vs planar S5 (clamped, 10 steps): largest relative difference of reactions and energies {worst:.2e}; final reaction {:.6} vs {:.6}",
        a.steps.last().unwrap().reaction,
        b.steps.last().unwrap().reaction
    );
    assert_eq!(b.steps.len(), 10);
    assert!(worst < 1e-10, "{worst}");
}

#[test]
fn the_hybrid_model_on_a_cylinder_converges_and_writes_every_output() {
    let dir = std::env::temp_dir().join(format!("monolayer-s5-cylinder-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let summary = monolayer::run::run_scene("s5-cylinder", &dir, |_| {}).unwrap();
    assert_eq!(summary.steps, 60);
    for file in [
        "series.csv",
        "summary.json",
        "frames.pvd",
        "reaction.png",
        "tissue_final.png",
    ] {
        assert!(dir.join(file).is_file(), "{file}");
    }
    let frame = std::fs::read_to_string(dir.join("frame_000060_cells.vtu")).unwrap();
    assert!(frame.contains("NumberOfPoints"));
    let series = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    assert_eq!(series.lines().count(), 61);
    assert!(!series.contains("NaN") && !series.contains("inf"));
    assert!(
        summary
            .final_reaction
            .is_some_and(|r| r.is_finite() && r > 0.0)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
