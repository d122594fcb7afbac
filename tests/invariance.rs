//! Invariance of Newton (issue 37, item 5): the same physics in another
//! place gives the same iterations and the same state.

use monolayer::pipeline::StepObserver;
use monolayer::prelude::System;
use monolayer::scenes::stretch::{
    Stretch, StretchRun, StretchStep, run_stretch, run_stretch_with_hooks,
};
use monolayer::solver::ForceScale;
use monolayer::tissue::Tissue;
use monolayer::tissue::points::{Centres, rectangle_grid};
use std::sync::Arc;

/// Keeps the state at every converged step.
struct Record<'a>(&'a mut Vec<Vec<f64>>);

impl StepObserver<StretchStep> for Record<'_> {
    fn converged(&mut self, _: &Tissue, _: &System, state: &[f64], _: &StretchStep) {
        self.0.push(state.to_vec());
    }
}

/// S5 on its own grid's points, moved by `offset` cell spacings in x and
/// in y.
fn s5_at(offset: f64) -> StretchRun {
    let mut scene = Stretch::s5(1.0, 0.1, 5.0);
    let ny = scene.grid_y.unwrap_or(scene.grid);
    let points: Vec<[f64; 2]> = rectangle_grid(scene.grid, ny, scene.amplitude, scene.seed)
        .into_iter()
        .map(|[x, y]| [x + offset, y + offset])
        .collect();
    scene.centres = Centres::File {
        path: "moved".into(),
        points: Arc::new(points),
    };
    run_stretch(&scene).unwrap_or_else(|e| panic!("offset {offset}: {e}"))
}

/// S5 10³ cell spacings from the origin takes Newton's iterations of S5
/// at it, step for step, and ends at its state: the reactions agree to
/// 1e-10 at every step (measured: 6.8e-12). Before the measured round-off
/// floor, the moved S5 took 3 iterations where S5 took 2 in steps 1–9
/// (its residual's floor, 5e-12, lies above the "far below tolerance"
/// 1e-13 that S5 reaches), and its line search cut a good step at step 1
/// (the energy's round-off grows with the coordinates), leaving the
/// reaction 9.5e-8 off.
#[test]
fn s5_far_from_the_origin_takes_the_same_iterations_to_the_same_state() {
    let (here, there) = (s5_at(0.0), s5_at(1e3));
    assert_eq!(here.steps.len(), there.steps.len());
    for (a, b) in here.steps.iter().zip(&there.steps) {
        assert_eq!(
            a.iterations, b.iterations,
            "step {}: {} iterations at the origin, {} far from it",
            a.step, a.iterations, b.iterations
        );
        let gap = (b.reaction / a.reaction - 1.0).abs();
        assert!(
            gap <= 1e-10,
            "step {}: reactions {} and {}",
            a.step,
            a.reaction,
            b.reaction
        );
    }
}

/// S5 with every stiffness × 10³ (the nodal and vertex bars, the area
/// penalty and the ξ-penalty) and its Newton's force scale × 10³
/// (`newton.force_scale`, the force the residual tolerance is measured
/// against: 1 for the built-in scenes, the source's unit stiffness) takes
/// the plain S5's iterations at every step to its state: the positions
/// agree to 1e-10 of the displacement at every step's end, and the
/// reactions are 10³ times the plain ones to 1e-10. The floors, shifts
/// and line-search slacks are measured against the model's own forces
/// and stiffness already; the tolerance alone is absolute.
#[test]
fn s5_with_every_stiffness_scaled_takes_the_same_iterations_to_the_same_state() {
    let plain_scene = Stretch::s5(1.0, 0.1, 5.0);
    let mut scene = Stretch::s5(1e3, 1e2, 5e3);
    scene.spec.xi_penalty = 1e3 * plain_scene.spec.xi_penalty;
    scene.newton.tolerances.force_scale = ForceScale::Fixed(1e3);
    let (mut plain_states, mut stiff_states) = (Vec::new(), Vec::new());
    let plain =
        run_stretch_with_hooks(&plain_scene, &mut (), &mut Record(&mut plain_states)).unwrap();
    let stiff = run_stretch_with_hooks(&scene, &mut (), &mut Record(&mut stiff_states)).unwrap();
    assert_eq!(plain.steps.len(), 60);
    assert_eq!(stiff.steps.len(), 60);
    // the absolute tolerance alone is 10³ times stricter on the stiff S5:
    // 120 iterations (2 at every step) where the plain S5 takes 74
    let total = |run: &StretchRun| run.steps.iter().map(|s| s.iterations).sum::<usize>();
    scene.newton.tolerances.force_scale = ForceScale::Fixed(1.0);
    let absolute = run_stretch(&scene).unwrap();
    assert_eq!((total(&plain), total(&absolute)), (74, 120));
    let start = plain.tissue.initial_state();
    for ((a, b), (ua, ub)) in plain
        .steps
        .iter()
        .zip(&stiff.steps)
        .zip(plain_states.iter().zip(&stiff_states))
    {
        assert_eq!(
            a.iterations, b.iterations,
            "step {}: {} iterations, {} with the stiffness × 10³",
            a.step, a.iterations, b.iterations
        );
        let reaction = (b.reaction / (1e3 * a.reaction) - 1.0).abs();
        assert!(
            reaction <= 1e-10,
            "step {}: reactions {} and {}",
            a.step,
            a.reaction,
            b.reaction
        );
        let moved = ua
            .iter()
            .zip(&start)
            .map(|(u, s)| (u - s) * (u - s))
            .sum::<f64>()
            .sqrt();
        let gap = ua
            .iter()
            .zip(ub.iter())
            .map(|(u, v)| (u - v) * (u - v))
            .sum::<f64>()
            .sqrt();
        assert!(
            gap <= 1e-10 * moved,
            "step {}: states {gap:.3e} apart, displacement {moved:.3e}",
            a.step
        );
    }
}
