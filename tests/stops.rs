//! Newton's stops tell the truth (issue 37, item 6): each typed stop is
//! provoked here, and its message names the cause.

use faer::sparse::{SymbolicSparseColMat, SymbolicSparseColMatRef};
use monolayer::elements::law::Material;
use monolayer::network::{Bar, BarNetwork};
use monolayer::prelude::*;
use monolayer::solver::{Problem, SparseCholesky, TrustRegion, newton};

/// `W = ½ (x − 1)²` in one unknown, with a tangent `stiffness` that is
/// wrong (the true one is 1): Newton's steps are `stiffness` times too
/// short, and the residual stalls at its start.
struct WrongTangent {
    pattern: SymbolicSparseColMat<usize>,
    stiffness: f64,
}

impl WrongTangent {
    fn new(stiffness: f64) -> Self {
        let pattern = SymbolicSparseColMat::new_checked(1, 1, vec![0, 1], None, vec![0]);
        Self { pattern, stiffness }
    }
}

impl Problem for WrongTangent {
    fn dim(&self) -> usize {
        1
    }
    fn pattern(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.pattern.as_ref()
    }
    fn diagonal(&self) -> &[usize] {
        &[0]
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        0.5 * (x[0] - 1.0).powi(2)
    }
    fn residual(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        g[0] = x[0] - 1.0;
        self.energy(x)
    }
    fn residual_tangent(&mut self, x: &[f64], g: &mut [f64], values: &mut [f64]) -> f64 {
        values[0] = self.stiffness;
        self.residual(x, g)
    }
    /// Forces of 10 summed to the residual (not all at the floor).
    fn force_scale(&self) -> Option<f64> {
        Some(10.0)
    }
}

/// A residual of 0.9 that a (wrong) tangent of 10¹³ cannot move lies
/// below the floor's estimate (10⁴ ε · 10¹³ |x| = 2.2), but the floor measured
/// there is 2e-16: Newton has stagnated, and says so — where it used to
/// call this the round-off floor and ask to rescale the problem.
#[test]
fn a_residual_that_stalls_far_above_its_measured_floor_is_stagnation() {
    let mut problem = WrongTangent::new(1e13);
    let mut linear = SparseCholesky::new(problem.pattern()).unwrap();
    let mut x = vec![0.1];
    let error = newton(
        &mut problem,
        &mut x,
        &mut linear,
        &NewtonOptions::default(),
        &mut (),
    )
    .unwrap_err();
    match error {
        SolveError::Stagnated {
            residual, floor, ..
        } => {
            assert!((residual - 0.9).abs() < 1e-6, "{error}");
            assert!(floor < 1e-14, "{error}");
        }
        other => panic!("expected stagnation, got {other}"),
    }
    let text = error.to_string();
    assert!(
        text.contains("stagnated") && text.contains("newton.trust_region = true"),
        "{text}"
    );
    // with a trust region already, the next step it names is another
    let options = NewtonOptions {
        trust_region: Some(TrustRegion::default()),
        ..NewtonOptions::default()
    };
    let mut x = vec![0.1];
    let error = newton(&mut problem, &mut x, &mut linear, &options, &mut ()).unwrap_err();
    let text = error.to_string();
    assert!(
        matches!(
            error,
            SolveError::Stagnated {
                trust_region: true,
                ..
            }
        ) && !text.contains("newton.trust_region")
            && text.contains("smaller load steps"),
        "{text}"
    );
}

/// A parallelogram linkage of bars 10⁶ long (a mechanism: it sways
/// freely), its left side pinned, started with its right side pulled
/// 10⁴ to the right so that its horizontal bars are stretched. With no
/// load, Newton relaxes it into a stress-free sway: the forces vanish to
/// the round-off of coordinates of 10⁶, which lies above the absolute
/// 2e-12 that once decided "stress-free" — the stop is the round-off
/// floor, an equilibrium, not "unresolved: rescale the problem".
#[test]
fn a_floppy_linkage_relaxed_far_from_the_origin_is_an_equilibrium() {
    let l = 1e6;
    let mut net = BarNetwork::default();
    for (x, y) in [(0.0, 0.0), (l, 0.0), (l, l), (0.0, l)] {
        net.node(x, y);
    }
    for (i, j) in [(0, 1), (1, 2), (2, 3), (3, 0)] {
        net.bars.push(Bar {
            i,
            j,
            k: 1.0,
            rest: Some(l),
            material: Material::Elastic,
        });
    }
    net.pin(0).pin(3);
    let mut system = net.system().unwrap();
    let mut u = net.state();
    u[2] += 1e-2 * l;
    u[4] += 1e-2 * l;
    let options = NewtonOptions {
        max_iterations: 200,
        ..NewtonOptions::default()
    };
    let report = system
        .solve(&mut u, &options, &mut ())
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(report.energy.abs() <= 1e-12 * l, "{report:?}");
    // every bar at its rest length to round-off
    for (i, j) in [(0usize, 1usize), (1, 2), (2, 3)] {
        let (p, q) = (net.position(&u, i), net.position(&u, j));
        let length = (p - q).norm();
        assert!((length / l - 1.0).abs() <= 1e-9, "bar {i}–{j}: {length}");
    }
}
