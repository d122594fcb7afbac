//! Invariance of Newton (issue 37, item 5): the same physics in another
//! place gives the same iterations and the same state.

use monolayer::scenes::stretch::{Stretch, StretchRun, run_stretch};
use monolayer::tissue::points::{Centres, rectangle_grid};
use std::sync::Arc;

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
