//! The cost of remodelling in S5 on a Delaunay-updated topology (spec §8;
//! issue 5 asks for < 20 % of the run).
//!
//! First the share as the scene reports it ([`StretchRun::remodel_seconds`]
//! over [`StretchRun::seconds`], the fastest of a few runs), then the split
//! of the remodelling by stage, timed in a loop that repeats the scene's
//! stages by hand (same grips, same calls): the check for a changed
//! topology (its cheap recognition that nothing changed, else the repaired
//! or rebuilt triangulation and its filtering), transfer of the state onto
//! it (the new tissue, diff, laws, model), recording the map's targets, the map (one
//! [`EquilibriumMap`] kept over the run, as the scene keeps it),
//! and the rebuild of the system (assembler, sparsity pattern, symbolic
//! factorisation).
//!
//! The last row re-triangulates with S7's flip hysteresis (0.3 rad, see
//! [`monolayer::tissue::TissueSpec::flip_hysteresis`]) instead of plain
//! Delaunay: not S5, but what fewer rebuilds would buy.
//!
//! *Per rebuild*: the remodelling time per remodelled step, in load steps
//! of the rest of the run (its Newton solves and measures); *bound*: what
//! it must stay below for the 20 % share at this run's rebuild frequency
//! (`¼ · steps / rebuilds`). A run that remodels at every step needs a
//! remodelled step cheaper than a quarter of a load step's solve.
//!
//!     cargo run --release --example remodel_cost [repeats]

use monolayer::pipeline::Remodel;
use monolayer::remodel::{
    EquilibriumMap, MapNetworks, MapTargets, MapVariant, RestPolicy, remesh_onto,
};
use monolayer::scenes::stretch::{Stretch, StretchRun, grips, run_stretch};
use monolayer::system::System;
use monolayer::tissue::points::perturbed_grid;
use monolayer::tissue::{AreaTransfer, Tissue};
use monolayer::topology::Topology;
use std::time::Instant;

fn scene(k_nodal: f64, areas: f64, networks: MapNetworks, hysteresis: f64) -> Stretch {
    let mut scene = Stretch {
        remodel: Some(Remodel {
            policy: RestPolicy::Refresh,
            map: Some((networks, MapVariant::Consistent)),
            scope: Default::default(),
        }),
        ..Stretch::s5(k_nodal, 0.1 / k_nodal, areas)
    };
    scene.spec.flip_hysteresis = hysteresis;
    // cells keep their pressure across a neighbour change: with their
    // reference area kept, the ring's jump in area starts Newton far from
    // equilibrium and the tissue crumples (see `AreaTransfer`)
    if areas > 0.0 {
        scene.spec.area_transfer = AreaTransfer::KeepPressure;
    }
    scene
}

/// Seconds per stage.
#[derive(Default, Clone, Copy)]
struct Split {
    solve: f64,
    triangulate: f64,
    transfer: f64,
    targets: f64,
    map: f64,
    system: f64,
    rebuilds: usize,
}

/// The scene's stages by hand (its grips, a fixed step size), each timed.
fn split(scene: &Stretch) -> Result<Split, Box<dyn std::error::Error>> {
    let mut s = Split::default();
    let remodel = scene.remodel.expect("a remodelling scene");
    let mut tissue = Tissue::new(
        perturbed_grid(scene.grid, scene.amplitude, scene.seed),
        scene.spec.clone(),
    )?;
    let right = tissue.right_side(0.5);
    let x0: Vec<f64> = right.iter().map(|&i| tissue.nodes[i][0]).collect();
    let mut u = tissue.initial_state();
    let mut system = System::new(tissue.build_model()?, grips(scene, &tissue).0)?;
    let mut mapper = EquilibriumMap::new();
    let full = scene.stretch * scene.grid as f64;
    for step in 1..=scene.steps {
        let fraction = step as f64 / scene.steps as f64;
        for (&i, &x) in right.iter().zip(&x0) {
            u[tissue.dofs.node(i, 0)] = x + full * fraction;
        }
        let t = Instant::now();
        system.solve(&mut u, &scene.newton, &mut ())?;
        system.commit(&u);
        s.solve += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let n = tissue.nodes.len();
        let positions: Vec<[f64; 2]> = (0..n).map(|i| tissue.node_position(&u, i)).collect();
        let changed = Topology::updated(
            &tissue.topology,
            &positions,
            tissue.spec.tol_r,
            tissue.spec.flip_hysteresis,
        )?;
        s.triangulate += t.elapsed().as_secs_f64();
        let Some(topology) = changed else {
            continue;
        };
        let t = Instant::now();
        let mut r = remesh_onto(&tissue, system.model(), &u, topology, remodel.policy)?;
        s.transfer += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let targets = MapTargets::record(&tissue, system.model(), &u);
        s.targets += t.elapsed().as_secs_f64();
        let t = Instant::now();
        if let Some((networks, variant)) = remodel.map {
            mapper.map(
                &r.tissue.sets,
                &mut r.model,
                &r.state,
                &targets,
                networks,
                variant,
            )?;
        }
        s.map += t.elapsed().as_secs_f64();
        let t = Instant::now();
        system = System::rebuilt(r.model, grips(scene, &r.tissue).0, &system)?;
        s.system += t.elapsed().as_secs_f64();
        s.rebuilds += 1;
        (tissue, u) = (r.tissue, r.state);
    }
    Ok(s)
}

fn fastest(scene: &Stretch, repeats: usize) -> Result<StretchRun, Box<dyn std::error::Error>> {
    let mut best: Option<StretchRun> = None;
    for _ in 0..repeats {
        let run = run_stretch(scene)?;
        if best.as_ref().is_none_or(|b| run.seconds < b.seconds) {
            best = Some(run);
        }
    }
    best.ok_or_else(|| "no run".into())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(3);
    // the last row is not S5 (spec §10 re-triangulates by plain Delaunay):
    // S7's flip hysteresis, for the decision the bound asks for
    let configs = [
        ("10, full, λ_A = 0", 1.0, 0.0, MapNetworks::Full, 0.0),
        (
            "10, split, λ_A = 0",
            1.0,
            0.0,
            MapNetworks::SplitBalanced,
            0.0,
        ),
        ("10, full, λ_A = 5", 1.0, 5.0, MapNetworks::Full, 0.0),
        ("0.1, full, λ_A = 0", 0.1, 0.0, MapNetworks::Full, 0.0),
        (
            "0.1, split, λ_A = 0",
            0.1,
            0.0,
            MapNetworks::SplitBalanced,
            0.0,
        ),
        ("0.1, full, hyst. 0.3", 0.1, 0.0, MapNetworks::Full, 0.3),
    ];
    println!("S5 on a Delaunay-updated topology, fastest of {repeats} runs");
    println!("(k_D / k_V, map (balanced split), area penalty)");
    println!(
        "{:<20} {:>8} {:>9} {:>7} {:>7} {:>9} {:>12} {:>9}",
        "", "run (s)", "remodel", "share", "events", "rebuilds", "per rebuild", "bound"
    );
    for &(label, kd, areas, networks, hysteresis) in &configs {
        let run = fastest(&scene(kd, areas, networks, hysteresis), repeats)?;
        let events: usize = run
            .steps
            .iter()
            .map(|s| s.nodal_events + s.vertex_events)
            .sum();
        let rebuilds = run.steps.iter().filter(|s| s.map.is_some()).count();
        // a remodelled step's cost in load steps of the rest of the run; the
        // share is below 20 % iff (rebuilds / steps) · per rebuild < 1/4
        let rest = (run.seconds - run.remodel_seconds) / run.steps.len() as f64;
        let per_rebuild = run.remodel_seconds / rebuilds.max(1) as f64 / rest;
        let bound = 0.25 * run.steps.len() as f64 / rebuilds.max(1) as f64;
        println!(
            "{label:<20} {:>8.3} {:>9.3} {:>6.1}% {events:>7} {rebuilds:>9} {per_rebuild:>11.2}× {bound:>8.2}×",
            run.seconds,
            run.remodel_seconds,
            100.0 * run.remodel_seconds / run.seconds
        );
    }
    println!("\nsplit by stage (ms, summed over the run; fastest of {repeats})");
    println!(
        "{:<20} {:>8} {:>11} {:>9} {:>8} {:>7} {:>8}",
        "", "solve", "triangulate", "transfer", "targets", "map", "system"
    );
    for &(label, kd, areas, networks, hysteresis) in &configs {
        let mut best: Option<Split> = None;
        for _ in 0..repeats {
            let s = split(&scene(kd, areas, networks, hysteresis))?;
            let total = |s: &Split| s.triangulate + s.transfer + s.targets + s.map + s.system;
            if best.as_ref().is_none_or(|b| total(&s) < total(b)) {
                best = Some(s);
            }
        }
        let s = best.unwrap_or_default();
        println!(
            "{label:<20} {:>8.1} {:>11.1} {:>9.1} {:>8.1} {:>7.1} {:>8.1}",
            1e3 * s.solve,
            1e3 * s.triangulate,
            1e3 * s.transfer,
            1e3 * s.targets,
            1e3 * s.map,
            1e3 * s.system
        );
    }
    Ok(())
}
