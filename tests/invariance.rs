//! Invariance of Newton (issue 37, item 5): the same physics in another
//! place gives the same iterations and the same state.

use monolayer::pipeline::StepObserver;
use monolayer::prelude::NewtonOptions;
use monolayer::prelude::System;
use monolayer::scenes::stretch::{
    Stretch, StretchRun, StretchStep, run_stretch, run_stretch_with_hooks,
};
use monolayer::solver::{
    ConvergenceTest, ForceScale, Iteration, Newton, Problem, Progress, SparseCholesky, TrustRegion,
    Verdict,
};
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

/// A length `x` and a dimensionless `ξ` (a relaxed vertex's coordinate)
/// in the length unit `ell`: `W = (u² − 1)² + (ξ − u/2)² + ξ⁴/4 − u/5`
/// with `u = x / ell` — the same energy in every unit, indefinite at the
/// start `u = 0.1` (`∂²W/∂u² < 0`), so that the trust region shifts.
struct Mixed {
    ell: f64,
    pattern: faer::sparse::SymbolicSparseColMat<usize>,
    units: Option<Vec<usize>>,
}

impl Mixed {
    fn new(ell: f64, with_units: bool) -> Self {
        let pattern = faer::sparse::SymbolicSparseColMat::new_checked(
            2,
            2,
            vec![0, 2, 3],
            None,
            vec![0, 1, 1],
        );
        Self {
            ell,
            pattern,
            units: with_units.then(|| vec![0, 1]),
        }
    }
}

impl Problem for Mixed {
    fn dim(&self) -> usize {
        2
    }
    fn pattern(&self) -> faer::sparse::SymbolicSparseColMatRef<'_, usize> {
        self.pattern.as_ref()
    }
    fn diagonal(&self) -> &[usize] {
        &[0, 2]
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        let (u, xi) = (x[0] / self.ell, x[1]);
        (u * u - 1.0).powi(2) + (xi - 0.5 * u).powi(2) + 0.25 * xi.powi(4) - 0.2 * u
    }
    fn residual(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let (u, xi) = (x[0] / self.ell, x[1]);
        g[0] = (4.0 * u * (u * u - 1.0) - (xi - 0.5 * u) - 0.2) / self.ell;
        g[1] = 2.0 * (xi - 0.5 * u) + xi.powi(3);
        self.energy(x)
    }
    fn residual_tangent(&mut self, x: &[f64], g: &mut [f64], values: &mut [f64]) -> f64 {
        let (u, xi) = (x[0] / self.ell, x[1]);
        values[0] = (12.0 * u * u - 4.0 + 0.5) / (self.ell * self.ell);
        values[1] = -1.0 / self.ell;
        values[2] = 2.0 + 3.0 * xi * xi;
        self.residual(x, g)
    }
    fn units(&self) -> Option<&[usize]> {
        self.units.as_deref()
    }
}

/// Converged after 12 iterations, whatever the state: the iterates, not a
/// tolerance (whose norm would mix the units), are compared.
struct Twelve;

impl ConvergenceTest for Twelve {
    fn verdict(&self, p: &Progress) -> Verdict {
        if p.iteration >= 12 {
            Verdict::Converged
        } else {
            Verdict::Continue
        }
    }
    fn residual_tolerance(&self, _: &Progress) -> f64 {
        f64::INFINITY
    }
    fn unmet(&self, _: &Progress) -> String {
        "fewer than 12 iterations".into()
    }
}

/// The energies of the trust region's iterates on [`Mixed`] in the length
/// unit `ell`, and its last state as `(u, ξ)`.
fn mixed_iterates(ell: f64, with_units: bool) -> (Vec<f64>, [f64; 2]) {
    let mut problem = Mixed::new(ell, with_units);
    let linear = SparseCholesky::new(problem.pattern()).unwrap();
    let options = NewtonOptions {
        trust_region: Some(TrustRegion::default()),
        ..NewtonOptions::default()
    };
    let mut newton = Newton::from_options(linear, &options).with_convergence(Twelve);
    let mut x = [0.1 * ell, 0.0];
    let mut energies = Vec::new();
    newton
        .solve(&mut problem, &mut x, &mut |it: &Iteration| {
            energies.push(it.energy)
        })
        .unwrap();
    (energies, [x[0] / ell, x[1]])
}

/// The trust region's shift is measured on each unit's own diagonal
/// ([`Problem::units`]): a length unit 1 000 times smaller (`x` in 10³
/// times larger numbers, its stiffness 10⁶ times smaller) gives the same
/// iterates — the energies at each of the 12 iterations to 1e-12, the
/// state `(x / ℓ, ξ)` to 1e-12. With one `μ I` over both (the problem
/// telling no units) the unit weighs the shift: the energies part by
/// more than 1e-3 (measured: 0.17).
#[test]
fn the_trust_region_steps_do_not_depend_on_the_length_unit() {
    let (plain, end) = mixed_iterates(1.0, true);
    let (small, small_end) = mixed_iterates(1e3, true);
    assert_eq!(plain.len(), small.len());
    for (k, (a, b)) in plain.iter().zip(&small).enumerate() {
        assert!(
            (a - b).abs() <= 1e-12 * a.abs().max(1.0),
            "iteration {k}: W = {a} and {b}"
        );
    }
    for (a, b) in end.iter().zip(&small_end) {
        assert!((a - b).abs() <= 1e-12, "states {end:?} and {small_end:?}");
    }
    // the iterates moved: the start is not where they end
    assert!((end[0] - 0.1).abs() > 0.5, "{end:?}");
    let (mixed, _) = mixed_iterates(1e3, false);
    let apart = plain
        .iter()
        .zip(&mixed)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        apart > 1e-3,
        "one μI over both units: energies {apart:.3e} apart"
    );
    println!("one μI: energies {apart:.3e} apart");
}
