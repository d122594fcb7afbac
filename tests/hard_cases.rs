//! The hard cases of Newton (issue 37) that the trust region
//! ([`TrustRegion`]) holds: a sheet of bars hanging from two corners (a
//! mechanism at its flat start) and S5 on tilted planes (a membrane whose
//! flat state is soft out of its plane).

use monolayer::elements::law::Material;
use monolayer::network::{Bar, BarNetwork, BarNetwork3};
use monolayer::prelude::*;
use monolayer::scenes::stretch::{Stretch, Surface, run_surface_stretch};
use monolayer::solver::TrustRegion;

/// `|Σ R_z| / W − 1` at `u`: the pins' vertical reactions against the
/// weight they carry.
fn reaction_error(n: usize, system: &System, u: &[f64], weight: f64) -> f64 {
    let g = system.residual(u);
    let rz: f64 = [0, n - 1].iter().map(|&c| g[3 * c + 2]).sum();
    (rz.abs() / weight - 1.0).abs()
}

/// The sheet hangs: the trust region reaches the equilibrium whose pins
/// carry the whole weight to 1e-10 (at 20 × 20: 375 iterations, where the
/// line search with the shifted tangent takes 458; at 50 × 50 neither
/// converges in 2 000 — continuation and negative curvature are for that).
#[test]
fn a_sheet_hanging_from_two_corners_reaches_its_equilibrium() {
    let (n, weight) = (20, 1e-2);
    let net = BarNetwork3::hanging_sheet(n, weight);
    let mut system = net.system().unwrap();
    let mut u = net.state();
    let options = NewtonOptions {
        trust_region: Some(TrustRegion::default()),
        max_iterations: 2000,
        ..NewtonOptions::default()
    };
    let report = system.solve(&mut u, &options, &mut ()).unwrap();
    let error = reaction_error(n, &system, &u, weight);
    assert!(error <= 1e-10, "Σ R_z / W − 1 = {error:.3e}: {report:?}");
    // it hangs below its pins, not at their height
    let lowest = (0..n * n)
        .map(|i| net.position(&u, i)[2])
        .fold(0.0, f64::min);
    assert!(lowest < -0.9, "lowest node at z = {lowest}");
}

/// S5's stretch on planes through the x axis tilted by 0, 0.3, 0.7 and
/// π/2 (issue 37, acceptance (c)): the physics is the same at every tilt,
/// and so is the solve, with the line search (the default) and with the
/// trust region. The flat state of step 1 is a saddle in space (the sheet
/// is compressed across and buckles out of its plane, λ_min = −1.5e-2 of
/// the tangent's mean diagonal 2.4), whose gradient has no component out
/// of the plane — none at tilt 0, round-off at the others; each tilt
/// leaves it by the same step along negative curvature (the hard case)
/// and the four runs take the same iterations at every step, none cut
/// (measured with the trust region: 17, 6, 4, 4, 3, 3, 3, 3, 3, 2 at
/// every tilt; with the line search 18, 6, 4, 3, 3, 3, 3, 2, 2, 2), with
/// the energies and reactions equal to 1e-10 relative with the residual
/// tolerance at 1e-12 (measured: 1e-14). Before, step 1 took 39, 36, 34
/// and 31 iterations with the trust region and 46, 43 and 45 with the
/// line search, which stagnated at tilt 0.3 (1.2e3 factorisations at
/// 0.7): the tilted runs buckled by round-off while the others converged
/// linearly to the flat saddle.
fn s5_on_tilted_planes_gives_one_result(trust_region: Option<TrustRegion>) {
    let mut runs = Vec::new();
    for angle in [0.0, 0.3, 0.7, std::f64::consts::FRAC_PI_2] {
        let mut scene = Stretch::s5(1.0, 0.1, 5.0);
        scene.surface = Surface::TiltedPlane { angle };
        scene.newton.trust_region = trust_region;
        scene.newton.tolerances.residual = Some(1e-12);
        (scene.steps, scene.stretch) = (10, 0.05);
        let run = run_surface_stretch(&scene).unwrap_or_else(|e| panic!("tilt {angle}: {e}"));
        assert_eq!(run.steps.len(), 10, "tilt {angle}");
        runs.push((angle, run));
    }
    let (_, flat) = &runs[0];
    for (angle, run) in &runs {
        for (a, b) in flat.steps.iter().zip(&run.steps) {
            assert_eq!(b.cuts, 0, "tilt {angle}, step {}: cut", b.step);
            assert!(
                a.iterations.abs_diff(b.iterations) <= 1,
                "step {}: {} iterations at tilt 0, {} at tilt {angle}",
                a.step,
                a.iterations,
                b.iterations
            );
            let (ea, eb) = (a.energies.total(), b.energies.total());
            assert!(
                (eb / ea - 1.0).abs() <= 1e-10,
                "step {}: energies {ea} at tilt 0 and {eb} at tilt {angle}",
                a.step
            );
            assert!(
                (b.reaction / a.reaction - 1.0).abs() <= 1e-10,
                "step {}: reactions {} and {}",
                a.step,
                a.reaction,
                b.reaction
            );
        }
    }
    // the buckled sheet, not the flat saddle: step 1's energy lies 20 %
    // below the flat equilibrium's (2.704e-3, the plane's S5 with both
    // ends held)
    let first = flat.steps[0].energies.total();
    assert!(
        (first / 2.150832e-3 - 1.0).abs() <= 1e-5,
        "step 1: W = {first}"
    );
}

#[test]
fn s5_on_tilted_planes_gives_one_result_with_the_line_search() {
    s5_on_tilted_planes_gives_one_result(None);
}

#[test]
fn s5_on_tilted_planes_gives_one_result_with_the_trust_region() {
    s5_on_tilted_planes_gives_one_result(Some(TrustRegion::default()));
}

/// A trust region's parameters out of range are refused before any
/// iteration, naming the parameter.
#[test]
fn trust_region_parameters_out_of_range_are_refused() {
    let net = BarNetwork3::hanging_sheet(3, 1e-2);
    let mut system = net.system().unwrap();
    for (bad, name) in [
        (
            TrustRegion {
                initial: 0.0,
                ..TrustRegion::default()
            },
            "initial",
        ),
        (
            TrustRegion {
                eta: 0.5,
                ..TrustRegion::default()
            },
            "eta",
        ),
        (
            TrustRegion {
                newton_below: f64::NAN,
                ..TrustRegion::default()
            },
            "newton_below",
        ),
        (
            TrustRegion {
                max_trials: 0,
                ..TrustRegion::default()
            },
            "max_trials",
        ),
    ] {
        let options = NewtonOptions {
            trust_region: Some(bad),
            ..NewtonOptions::default()
        };
        let mut u = net.state();
        let err = system.solve(&mut u, &options, &mut ()).unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains(&format!("newton.trust_region.{name}")),
            "{text}"
        );
        assert_eq!(u, net.state(), "{name}: the state moved");
    }
}

/// Two bars from pins at (±1, 0) to an apex at (0, 0), stress-free at the
/// apex heights ±`h`: the apex's start is an equilibrium (its bars push
/// horizontally) but a saddle, unstable upwards and downwards. Newton
/// with the line search stops there, balanced; the trust region finds
/// the tangent indefinite, leaves along its negative curvature and ends
/// at a stress-free apex.
#[test]
fn a_balanced_saddle_is_left_along_negative_curvature() {
    let h = 0.3;
    let mut net = BarNetwork::default();
    for x in [-1.0, 1.0, 0.0] {
        net.node(x, 0.0);
    }
    for i in [0, 1] {
        net.bars.push(Bar {
            i,
            j: 2,
            k: 1.0,
            rest: Some((1.0f64 + h * h).sqrt()),
            material: Material::Elastic,
        });
    }
    net.pin(0).pin(1);
    let mut system = net.system().unwrap();
    let mut u = net.state();
    let plain = system
        .solve(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap();
    assert_eq!((plain.iterations, u[5]), (0, 0.0), "{plain:?}");
    let options = NewtonOptions {
        trust_region: Some(TrustRegion::default()),
        ..NewtonOptions::default()
    };
    let report = system.solve(&mut u, &options, &mut ()).unwrap();
    assert!(
        (u[5].abs() / h - 1.0).abs() <= 1e-10,
        "apex at y = {}: {report:?}",
        u[5]
    );
    assert!(u[4].abs() <= 1e-12, "apex at x = {}", u[4]);
    assert!(report.energy.abs() <= 1e-20, "{report:?}");
}
