//! Mechanisms and unsupported structures (issue 37 items 3 and 4): the
//! sheet of bars hanging from two corners — whose flat start turns about
//! its pins' axis, a rigid rotation of π/2 — solved by the policy for
//! mechanisms and by the penalised solve, which never reports its
//! penalised state as an equilibrium; the free rigid modes of a
//! structure's constraints; and a loaded structure its supports do not
//! hold, refused before any iteration.

use monolayer::elements::nalgebra::{Rotation3, Vector3};
use monolayer::network::{BarNetwork, BarNetwork3};
use monolayer::prelude::*;
use monolayer::solver::{Iteration, ModePenalty, SolveError, Tolerances};
use monolayer::system::Polish;

/// `|Σ R_z| / W − 1` at `u`: the pins' vertical reactions against the
/// weight they carry.
fn reaction_error(n: usize, system: &System, u: &[f64], weight: f64) -> f64 {
    let g = system.residual(u);
    let rz: f64 = [0, n - 1].iter().map(|&c| g[3 * c + 2]).sum();
    (rz.abs() / weight - 1.0).abs()
}

/// The tolerance of the hanging sheet's solves: `‖g‖ ≤ 10⁻¹⁴` of the
/// gross force, below the round-off floor, where Newton stops at the floor
/// — the default 10⁻¹⁰ leaves the reactions 1.6e-9 off at 20 × 20.
fn tight() -> NewtonOptions {
    NewtonOptions {
        tolerances: Tolerances {
            residual: Some(1e-14),
            ..Tolerances::default()
        },
        max_iterations: 100,
        ..NewtonOptions::default()
    }
}

/// Acceptance (b): from the flat horizontal state the policy for
/// mechanisms turns the sheet by −π/2 about its pins' axis (the rigid
/// rotation of least energy), then Newton with the re-anchored shift
/// converges — 20 × 20: 7 iterations, the pins carrying the weight to
/// 8e-14; 50 × 50: 6 iterations, 2e-13 (0.2 s), where the trust region
/// from the flat state takes 375 iterations at 20 × 20 and does not
/// converge in 2 000 at 50 × 50.
#[test]
fn the_hanging_sheet_converges_from_flat_with_the_policy_for_mechanisms() {
    for n in [20, 50] {
        let weight = 1e-2;
        let net = BarNetwork3::hanging_sheet(n, weight);
        let mut system = net.system().unwrap();
        let mut u = net.state();
        let clock = std::time::Instant::now();
        let report = system.solve_mechanism(&mut u, &tight(), &mut ()).unwrap();
        let seconds = clock.elapsed().as_secs_f64();
        let error = reaction_error(n, &system, &u, weight);
        println!(
            "{n} × {n}: {} iterations, {} factorisations, {} re-anchorings, {seconds:.2} s, turned {:?}, Σ R_z / W − 1 = {error:.2e}",
            report.newton.iterations, report.newton.factorizations, report.sweeps, report.turned
        );
        assert!(
            error <= 1e-10,
            "{n}: Σ R_z / W − 1 = {error:.3e}: {report:?}"
        );
        assert_eq!(report.turned.len(), 1, "{report:?}");
        assert!(
            (report.turned[0] + std::f64::consts::FRAC_PI_2).abs() < 1e-9,
            "{report:?}"
        );
        assert!(report.newton.iterations <= 12, "{report:?}");
        // it hangs below its pins
        let lowest = (0..n * n)
            .map(|i| net.position(&u, i)[2])
            .fold(0.0, f64::min);
        assert!(lowest < -0.99, "lowest node at z = {lowest}");
    }
}

/// Item 4: the penalised solve of the hanging sheet penalises its 398
/// soft (out-of-plane) modes and reaches a state that carries none of the
/// weight (the old solve returned it as converged: Σ R_z / W − 1 = 0.995);
/// now it is polished — plain Newton fails from there, the policy for
/// mechanisms does it — and the returned state is the hanging equilibrium.
/// With too few iterations for any polish the answer is an error, never a
/// converged penalised state.
#[test]
fn the_penalised_solve_of_the_hanging_sheet_is_an_equilibrium_or_an_error() {
    let (n, weight) = (20, 1e-2);
    let net = BarNetwork3::hanging_sheet(n, weight);
    let mut system = net.system().unwrap();
    let mut u = net.state();
    let options = NewtonOptions {
        max_iterations: 30,
        ..tight()
    };
    let report = system
        .solve_penalised(&mut u, &options, &ModePenalty::default(), &mut ())
        .unwrap();
    let error = reaction_error(n, &system, &u, weight);
    println!(
        "{} modes, penalty force {:.2e}, unpenalised ‖g‖ {:.2e} → {:.2e}, {:?}, {} iterations; Σ R_z / W − 1 = {error:.2e}",
        report.modes.len(),
        report.force,
        report.penalised_residual,
        report.residual,
        report.polish,
        report.newton.iterations
    );
    assert!(error <= 1e-10, "Σ R_z / W − 1 = {error:.3e}: {report:?}");
    assert!(
        matches!(report.polish, Polish::Mechanism { .. }),
        "{:?}",
        report.polish
    );
    assert!(report.modes.len() >= 3, "{}", report.modes.len());
    // the penalised state was far from balanced: what the old solve returned
    assert!(
        report.penalised_residual > 1e3 * report.residual,
        "{report:?}"
    );
    // the polish stopped (an observer that cancels from the second Newton
    // run on): the penalised state is left, as an error naming why
    struct SecondRunCancelled(usize);
    impl monolayer::solver::Observer for SecondRunCancelled {
        fn iteration(&mut self, it: &Iteration) {
            self.0 += usize::from(it.iteration == 0);
        }
        fn cancelled(&mut self) -> bool {
            self.0 >= 2
        }
    }
    let mut u = net.state();
    let options = NewtonOptions::default();
    let err = system
        .solve_penalised(
            &mut u,
            &options,
            &ModePenalty::default(),
            &mut SecondRunCancelled(0),
        )
        .unwrap_err();
    let text = err.to_string();
    println!("{text}");
    assert!(matches!(err, SolveError::Unbalanced { .. }), "{text}");
    assert!(
        text.contains("not an equilibrium")
            && text.contains("plain Newton: cancelled")
            && text.contains("try System::solve_mechanism"),
        "{text}"
    );
    let SolveError::Unbalanced {
        residual,
        penalty_force,
        ..
    } = err
    else {
        unreachable!()
    };
    // the state left is the penalised one: the penalty carries the weight
    assert!(
        (penalty_force / weight - 0.0499).abs() < 1e-3,
        "{penalty_force}"
    );
    assert!(
        (residual / penalty_force - 1.0).abs() < 1e-6,
        "{residual} {penalty_force}"
    );
    assert!(reaction_error(n, &system, &u, weight) > 0.9);
}

/// A random rotation (from a fixed axis and angle) and a translation.
fn moved(p: [f64; 3]) -> [f64; 3] {
    let r = Rotation3::from_axis_angle(
        &monolayer::elements::nalgebra::Unit::new_normalize(Vector3::new(0.3, -0.8, 0.5)),
        1.1,
    );
    let q = r * Vector3::from(p) + Vector3::new(1e3, -2e3, 5e2);
    [q.x, q.y, q.z]
}

/// The free rigid modes come from the constraints and the geometry, and
/// move with it: the sheet pinned at two corners keeps the rotation about
/// the pins' axis alone — rotated and translated by 10³, the same axis,
/// rotated, through the moved pins (to 1e-9).
#[test]
fn the_free_rigid_modes_follow_the_geometry() {
    let plain = BarNetwork3::hanging_sheet(5, 1e-2);
    let mut turned = plain.clone();
    for x in &mut turned.nodes {
        *x = moved([x.x, x.y, x.z]).into();
    }
    for (net, axis, pin) in [
        (&plain, [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        (
            &turned,
            {
                let a = moved([1.0, 0.0, 0.0]);
                let o = moved([0.0; 3]);
                [a[0] - o[0], a[1] - o[1], a[2] - o[2]]
            },
            moved([0.0; 3]),
        ),
    ] {
        let system = net.system().unwrap();
        let modes = system.free_rigid_modes(&net.state());
        assert!(modes.translations.is_empty(), "{modes:?}");
        assert_eq!(modes.rotations.len(), 1, "{modes:?}");
        let r = modes.rotations[0];
        let a = Vector3::from(r.axis);
        let cross = a.cross(&Vector3::from(axis)).norm();
        assert!(cross < 1e-9, "axis {:?} against {axis:?}", r.axis);
        // the point lies on the axis through the pin
        let off = (Vector3::from(r.point) - Vector3::from(pin))
            .cross(&a)
            .norm();
        assert!(off < 1e-9, "point {:?}", r.point);
    }
}

/// A loaded network with no supports is refused before any iteration —
/// the net load along a free translation is the same at every state —
/// naming the direction and the free rigid modes, and saying to hold a
/// node; rotated and translated, it still is. Holding it against the
/// load's direction, or balancing the loads, is not refused.
#[test]
fn an_unsupported_loaded_network_is_refused_before_any_iteration() {
    let tetrahedron = |place: fn([f64; 3]) -> [f64; 3]| {
        let mut net = BarNetwork3::default();
        for p in [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ] {
            net.add_node(place(p));
        }
        for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
            net.bar(i, j, 1.0);
        }
        net
    };
    for place in [(|p| p) as fn([f64; 3]) -> [f64; 3], moved] {
        let mut net = tetrahedron(place);
        net.load(3, [0.0, 0.0, -1e-2]);
        let mut system = net.system().unwrap();
        let mut u = net.state();
        let mut log: Vec<Iteration> = Vec::new();
        let err = system
            .solve(&mut u, &NewtonOptions::default(), &mut log)
            .unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, SolveError::Unsupported { .. }), "{text}");
        assert!(
            text.contains("unsupported") && text.contains("along z") && text.contains("hold"),
            "{text}"
        );
        assert!(
            text.contains(
                "translation along x, translation along y, translation along z, rotation"
            ),
            "{text}"
        );
        assert!(log.is_empty() && u == net.state(), "an iteration was made");
        // the penalised solve and the policy for mechanisms refuse it too
        let err = system
            .solve_penalised(
                &mut u,
                &NewtonOptions::default(),
                &ModePenalty::default(),
                &mut (),
            )
            .unwrap_err();
        assert!(matches!(err, SolveError::Unsupported { .. }), "{err}");
        let err = system
            .solve_mechanism(&mut u, &NewtonOptions::default(), &mut ())
            .unwrap_err();
        assert!(matches!(err, SolveError::Unsupported { .. }), "{err}");
    }
    // a plane truss held only vertically: a horizontal load is refused,
    // a vertical one is carried
    for (load, refused) in [([1e-2, -1e-2], true), ([0.0, -1e-2], false)] {
        let mut truss = BarNetwork::pratt_truss(4, 1.0, 1.0);
        truss.supports.clear();
        truss.hold(0, 1).hold(4, 1);
        truss.load(2, load);
        let mut system = truss.system().unwrap();
        let mut u = truss.state();
        let result = system.solve(&mut u, &NewtonOptions::default(), &mut ());
        match result {
            Err(e @ SolveError::Unsupported { .. }) if refused => {
                let text = e.to_string();
                assert!(
                    text.contains("along x")
                        && text.contains("free rigid modes: translation along x"),
                    "{text}"
                );
            }
            Ok(report) if !refused => {
                let reaction: f64 = system.reactions(&u).total()[1];
                assert!((reaction - 1e-2).abs() <= 1e-12, "{reaction}: {report:?}");
            }
            other => panic!("load {load:?}: {other:?}"),
        }
    }
    // a free bar pulled apart by balanced loads: not unsupported
    let mut bar = BarNetwork::default();
    bar.node(0.0, 0.0);
    bar.node(1.0, 0.0);
    bar.bar(0, 1, 1.0);
    bar.load(0, [-1e-2, 0.0]).load(1, [1e-2, 0.0]);
    let mut system = bar.system().unwrap();
    let mut u = bar.state();
    match system.solve(&mut u, &NewtonOptions::default(), &mut ()) {
        Err(e @ SolveError::Unsupported { .. }) => panic!("{e}"),
        Ok(_) => {
            let length = ((u[2] - u[0]).powi(2) + (u[3] - u[1]).powi(2)).sqrt();
            assert!((length - 1.01).abs() < 1e-9, "length {length}");
        }
        Err(e) => println!("free bar: {e} (not an unsupported structure)"),
    }
}

/// A plane pendulum — a bar pinned at one end, horizontal, loaded at the
/// other — turns by −π/2 about its pin and hangs; held vertically at its
/// free end, nothing turns.
#[test]
fn a_plane_pendulum_turns_about_its_pin() {
    let pendulum = |held: bool| {
        let mut net = BarNetwork::default();
        net.node(2.0, 3.0);
        net.node(3.0, 3.0);
        net.bar(0, 1, 1.0).pin(0).load(1, [0.0, -1e-2]);
        if held {
            net.hold(1, 1);
        }
        net
    };
    let net = pendulum(false);
    let mut system = net.system().unwrap();
    let mut u = net.state();
    let report = system
        .solve_mechanism(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap();
    assert_eq!(report.turned.len(), 1, "{report:?}");
    assert!(
        (report.turned[0] + std::f64::consts::FRAC_PI_2).abs() < 1e-12,
        "{report:?}"
    );
    // it hangs straight down, stretched by the load: 1 + 0.01
    assert!(
        (u[2] - 2.0).abs() < 1e-12 && (u[3] - (3.0 - 1.01)).abs() < 1e-10,
        "{u:?}"
    );
    let net = pendulum(true);
    let system = net.system().unwrap();
    let mut u = net.state();
    assert!(system.free_rigid_modes(&u).is_empty());
    assert!(system.align_free_rotations(&mut u).is_empty());
    assert_eq!(u, net.state());
}
