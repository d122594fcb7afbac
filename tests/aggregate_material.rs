//! S2 remodelled at large forces: the hull filter keeps the material. A
//! re-tetrahedralised aggregate keeps every tetrahedron whose nodes were
//! a kept one before, and only new tetrahedra face the sliver rule
//! (`Tetrahedra::rebuild`). Before, the rule peeled tetrahedra that were
//! only stretched: S2 on the force-20 ramp lost bars (1 250 → 1 102 by
//! step 78), softened, ran away (displacement 74.8 at step 78 against
//! 4.19 frozen) and Newton failed at step 79.

use monolayer::aggregate::{Aggregate, SliverQuality};
use monolayer::pipeline::StepObserver;
use monolayer::scenes::aggregate::{
    AggregateExtension, AggregateStep, final_ratio, run_aggregate, run_aggregate_with_hooks,
};
use monolayer::system::System;
use monolayer::topology::tetra::{
    DEFAULT_TOL_Q, SliverMeasure, Tetrahedra, check_ball, tet_quality,
};

/// The sorted node sets of `tets`, sorted.
fn node_sets(tets: &[[u32; 4]]) -> Vec<[u32; 4]> {
    let mut v: Vec<[u32; 4]> = tets
        .iter()
        .map(|t| {
            let mut s = *t;
            s.sort_unstable();
            s
        })
        .collect();
    v.sort_unstable();
    v
}

/// The signed volume of tetrahedron `t` over the points `p`.
fn volume(p: &[[f64; 3]], t: &[u32; 4]) -> f64 {
    let [a, b, c, d] = t.map(|i| p[i as usize]);
    let e = |q: [f64; 3]| [q[0] - a[0], q[1] - a[1], q[2] - a[2]];
    let (u, v, w) = (e(b), e(c), e(d));
    (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0]))
        / 6.0
}

/// Every step's complex (the one it was solved on) and converged
/// positions, the reference positions, the rows.
#[derive(Default)]
struct Watch {
    complexes: Vec<Tetrahedra>,
    positions: Vec<Vec<[f64; 3]>>,
    reference: Vec<[f64; 3]>,
    rows: Vec<AggregateStep>,
}

impl StepObserver<AggregateStep, Aggregate> for Watch {
    fn converged(&mut self, body: &Aggregate, _: &System, u: &[f64], _: &AggregateStep) {
        self.complexes.push(body.tetrahedra.clone());
        self.positions.push(body.positions(u));
        if self.reference.is_empty() {
            self.reference = body.nodes.clone();
        }
    }

    fn completed(&mut self, row: &AggregateStep) {
        self.rows.push(*row);
    }
}

/// S2 remodelled on the force-20 ramp, new tetrahedra measured by
/// `sliver`, watched.
fn watch_force_20(sliver: SliverQuality) -> (Result<(), String>, Watch) {
    let scene = AggregateExtension {
        force: 20.0,
        sliver,
        ..AggregateExtension::s2(true)
    };
    let mut w = Watch::default();
    let run = run_aggregate_with_hooks(&scene, &mut (), &mut w);
    (run.map(|_| ()).map_err(|e| e.to_string()), w)
}

/// The reference volume `Σ vol_X` of a complex's kept tetrahedra over
/// that of the first step's.
fn reference_volume_change(w: &Watch, step: usize) -> f64 {
    let v =
        |t: &Tetrahedra| -> f64 { t.tetrahedra().iter().map(|t| volume(&w.reference, t)).sum() };
    v(&w.complexes[step]) / v(&w.complexes[0]) - 1.0
}

/// `monolayer run s2-remodel --set force.total=20` runs its 80 steps:
/// every complex is a ball attaching every node, no tetrahedron kept
/// before and still Delaunay is peeled (the plain rule would peel up to
/// 49 per step), the kept complex keeps the reference volume, and the
/// remodelled aggregate ends well above the frozen one (the source's
/// Fig. 4.2b), 4.06 × its displacement.
#[test]
fn s2_at_force_20_runs_80_steps_and_keeps_its_material() {
    let (run, w) = watch_force_20(SliverQuality::Current);
    run.unwrap();
    assert_eq!(w.rows.len(), 80);
    let (mut most_plain, mut persisted) = (0, 0);
    let mut volume_range = (0.0f64, 0.0f64);
    for s in 0..80 {
        let t = &w.complexes[s];
        assert!(t.isolated_nodes().is_empty(), "step {}", s + 1);
        check_ball(t.tetrahedra()).unwrap();
        if s == 0 {
            continue;
        }
        // the run's complex is the rebuild of the one before at the
        // positions before
        let before = &w.complexes[s - 1];
        let x = &w.positions[s - 1];
        assert_eq!(*t, before.rebuild(x, SliverMeasure::Current).unwrap());
        // no material peeled: every kept tetrahedron of the step before
        // that is still Delaunay is kept
        let kept = node_sets(t.tetrahedra());
        let material: Vec<[u32; 4]> = node_sets(t.unfiltered())
            .into_iter()
            .filter(|m| node_sets(before.tetrahedra()).binary_search(m).is_ok())
            .collect();
        assert!(
            material.iter().all(|m| kept.binary_search(m).is_ok()),
            "step {}",
            s + 1
        );
        persisted = persisted.max(t.persisted_count());
        // … which the plain rule on the same positions peels
        let plain = node_sets(Tetrahedra::build(x, DEFAULT_TOL_Q).unwrap().tetrahedra());
        let peeled = material
            .iter()
            .filter(|m| plain.binary_search(m).is_err())
            .count();
        most_plain = most_plain.max(peeled);
        // the material lost through the new tetrahedra: none (a gain is
        // slivers kept at the hull)
        let dv = reference_volume_change(&w, s);
        assert!(
            (-0.005..0.02).contains(&dv),
            "step {}: reference volume {dv:+.4}",
            s + 1
        );
        volume_range = (volume_range.0.min(dv), volume_range.1.max(dv));
    }
    // the aggregate necks: its length along x and the narrowest width in
    // y of its 9 layers of nodes (by reference x), at steps 1 and 80
    let shape = |s: usize| {
        let x = &w.positions[s];
        let extent = |of: &dyn Fn(usize) -> bool, c: usize| {
            let v = (0..x.len()).filter(|&i| of(i)).map(|i| x[i][c]);
            v.clone().fold(f64::NEG_INFINITY, f64::max) - v.fold(f64::INFINITY, f64::min)
        };
        let narrowest = (0..9)
            .map(|k| extent(&|i| (w.reference[i][0] - k as f64).abs() < 0.5, 1))
            .fold(f64::INFINITY, f64::min);
        (extent(&|_| true, 0), narrowest)
    };
    let ((l1, w1), (l80, w80)) = (shape(0), shape(79));
    eprintln!(
        "S2 at force 20 necks: length {l1:.2} → {l80:.2}, narrowest width {w1:.2} → {w80:.2}"
    );
    assert!(l80 > 3.0 * l1 && w80 < 0.7 * w1, "{l1} {l80} {w1} {w80}");
    let frozen = run_aggregate(
        &AggregateExtension {
            force: 20.0,
            ..AggregateExtension::s2(false)
        }
        .frozen(),
    )
    .unwrap();
    let curve = |s: &[AggregateStep]| {
        s.iter()
            .map(|s| (s.force, s.displacement))
            .collect::<Vec<_>>()
    };
    let (d, f) = (curve(&w.rows), curve(&frozen.steps));
    let ratio = final_ratio(&d, &f).unwrap();
    let at = |k: usize| d[k - 1].1 / f[k - 1].1;
    let iterations = w.rows.iter().map(|r| r.iterations).max().unwrap();
    let extra: usize = w.rows.iter().map(|r| r.factorizations - r.iterations).sum();
    let bars = w.rows.iter().map(|r| r.bars);
    let (fewest, most) = (bars.clone().min().unwrap(), bars.max().unwrap());
    eprintln!(
        "S2 at force 20: 80 steps; displacement remodelled {:.4}, frozen {:.4}: final ratio {ratio:.4} (Fig. 4.2b: the dynamic topology well above the frozen one); ratio at force 5, 10, 15, 17.5, 19.5: {:.3}, {:.3}, {:.3}, {:.3}, {:.3}; Newton at most {iterations} iterations, {extra} factorisations beyond one per iteration; bars {fewest}–{most}; up to {persisted} tetrahedra kept as material, up to {most_plain} of them peeled per step by the plain rule; reference volume {:+.4} to {:+.4} of the first step's",
        d[79].1,
        f[79].1,
        at(20),
        at(40),
        at(60),
        at(70),
        at(78),
        volume_range.0,
        volume_range.1,
    );
    assert!(
        most_plain >= 20,
        "the run provokes no peeling: {most_plain}"
    );
    assert!(w.rows.iter().all(|r| r.attaching == 0));
    for r in &w.rows {
        assert!((r.reaction + r.force).abs() < 1e-8 * r.force, "{r:?}");
    }
    // frozen: linear, 4.3014 at force 20
    assert!((f[79].1 - 4.3014).abs() < 1e-3, "{}", f[79].1);
    // remodelled: above the frozen curve everywhere past the first
    // events, 4.06 × at the end (the run of the plain rule failed)
    assert!((ratio - 4.062).abs() < 0.02, "{ratio}");
    assert!(at(20) > 1.03 && at(40) > at(20) && at(78) > 2.0 * at(60));
    assert!(iterations <= 10 && extra <= 10, "{iterations}, {extra}");
    assert!(fewest >= 1200, "{fewest}");
}

/// The sliver rule measures new tetrahedra on the current positions, not
/// on the reference ones. Measured on S2 at force 20: with the reference
/// positions the kept complex loses 7 % of its reference volume by step
/// 80 (new tetrahedra of stretched material, born of flips, are flat in
/// `X`) and peels new tetrahedra well shaped now (`q` up to 0.97); with
/// the current ones it keeps it to 0.5 % and peels only `q < 0.35`.
#[test]
fn new_tetrahedra_are_measured_on_the_current_positions() {
    let mut lost = Vec::new();
    for sliver in [SliverQuality::Current, SliverQuality::Reference] {
        let (run, w) = watch_force_20(sliver);
        run.unwrap();
        // the best current quality of a tetrahedron new to the Delaunay
        // tetrahedralisation that the filter peeled
        let mut best_peeled = 0.0f64;
        for s in 1..w.complexes.len() {
            let (before, t) = (&w.complexes[s - 1], &w.complexes[s]);
            let (old, kept) = (node_sets(before.unfiltered()), node_sets(t.tetrahedra()));
            for n in node_sets(t.unfiltered()) {
                if old.binary_search(&n).is_err() && kept.binary_search(&n).is_err() {
                    let q = tet_quality(n.map(|i| w.positions[s - 1][i as usize]));
                    best_peeled = best_peeled.max(q);
                }
            }
        }
        let dv = reference_volume_change(&w, 79);
        eprintln!(
            "S2 at force 20, new tetrahedra measured {sliver:?}: reference volume {dv:+.4} at step 80, final displacement {:.4}, best current q of a new tetrahedron peeled {best_peeled:.3}",
            w.rows[79].displacement
        );
        lost.push((dv, best_peeled));
    }
    assert!(
        lost[0].0.abs() < 0.005 && lost[0].1 < DEFAULT_TOL_Q,
        "{lost:?}"
    );
    assert!(lost[1].0 < -0.05 && lost[1].1 > 0.9, "{lost:?}");
}

/// Is the remodelled/frozen ratio physics or a runaway? Below force ≈ 16
/// it is converged in the load step (1.203, 1.210, 1.214 at force 15 on
/// ramps of 40, 80, 160 steps); beyond, the aggregate necks and flows
/// (each re-tetrahedralisation births stress-free bars), by as much as it
/// is re-tetrahedralised: at force 19 the ratio is 1.81, 2.33, 7.70, and
/// the 160-step ramp runs away (length 113 at step 155 of 160, a node
/// left only flat tetrahedra) until Newton fails at step 156. The final
/// ratio at force 20 is a figure of the ramp's step, as the remodelled
/// planar scenes were before their events moved inside the step.
#[test]
fn s2_flow_beyond_force_16_follows_the_load_step() {
    #[derive(Default)]
    struct Rows(Vec<AggregateStep>);
    impl StepObserver<AggregateStep, Aggregate> for Rows {
        fn completed(&mut self, row: &AggregateStep) {
            self.0.push(*row);
        }
    }
    let ramp = |steps, remodel| AggregateExtension {
        force: 20.0,
        steps,
        ..AggregateExtension::s2(remodel)
    };
    let frozen = run_aggregate(&ramp(80, false)).unwrap().steps;
    let frozen_at = |force: f64| {
        frozen
            .iter()
            .find(|s| (s.force - force).abs() < 1e-9)
            .unwrap()
            .displacement
    };
    let mut ratios = Vec::new();
    for steps in [40, 80, 160] {
        let mut rows = Rows::default();
        let run = run_aggregate_with_hooks(&ramp(steps, true), &mut (), &mut rows);
        let at = |force: f64| {
            rows.0
                .iter()
                .find(|s| (s.force - force).abs() < 1e-9)
                .map(|s| s.displacement / frozen_at(force))
        };
        let (r15, r19) = (at(15.0).unwrap(), at(19.0).unwrap());
        eprintln!(
            "S2 remodelled, force 20 in {steps} steps: ratio to frozen {r15:.3} at force 15, {r19:.3} at force 19; {}",
            match &run {
                Ok(_) => "runs to the end".to_string(),
                Err(e) => e.to_string(),
            }
        );
        assert_eq!(run.is_ok(), steps <= 80, "{steps}");
        ratios.push((r15, r19));
    }
    let r15 = ratios.iter().map(|r| r.0);
    let (lo, hi) = (
        r15.clone().fold(f64::INFINITY, f64::min),
        r15.fold(0.0, f64::max),
    );
    assert!(lo > 1.15 && hi / lo < 1.02, "{ratios:?}");
    assert!(
        ratios[1].1 > 1.2 * ratios[0].1 && ratios[2].1 > 2.0 * ratios[1].1,
        "{ratios:?}"
    );
}
