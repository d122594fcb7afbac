//! The Mikado hard case of Newton (issue 37, acceptance (a), at the test
//! size): a seeded random fibre network sheared by 10 % in 10 steps,
//! stretching only (floppy: shear modulus 0) and with bending κ = 10⁻³,
//! solved with the trust region and with the line search; the inertia at
//! the sheared state ([`System::inertia`]) against a dense eigen-solve.
//!
//! The network: 500 unit fibres in a box of side 10 (seed 1), 1 464 bars
//! kept over 2 446 free DOFs. (10³ bars in a box of side 10 lie below the
//! connectivity percolation of the fibres, ≈ 564 of them here: no cluster
//! then joins the two clamped borders, and the shear strains nothing. 500
//! fibres is the smallest count whose seed-1 network spans.) Near
//! percolation a spanning cluster of fibres pinned at their crossings is a
//! mechanism with bending too: both cases end floppy, their energy at the
//! round-off floor.

use monolayer::prelude::*;
use monolayer::solver::{Inertia, SolveError, TrustRegion};
use monolayer::synthetic::mikado::{Mikado, MikadoOptions};

/// The eigenvalues of the tangent at `u` (dense, ascending).
fn dense_eigenvalues(system: &System, u: &[f64]) -> Vec<f64> {
    let (k, _) = system.tangent(u);
    let n = k.rows();
    let mut m = faer::Mat::<f64>::zeros(n, n);
    for (v, (r, c)) in k.iter() {
        m[(r, c)] = *v;
    }
    m.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()
}

/// The network of the test with bending `kappa`.
fn network(kappa: f64) -> Mikado {
    let net = Mikado::generate(&MikadoOptions {
        fibres: 500,
        bending: kappa,
        ..MikadoOptions::default()
    })
    .unwrap();
    assert_eq!(net.bars.len(), 1464);
    assert!(net.spans(), "the network must join the clamped borders");
    net
}

/// Shears the network with `options`; asserts every step ends converged
/// or floppy (at the round-off floor of a relaxed network) in at most
/// `most` iterations, returns the iterations of each step, the sheared
/// system and its state.
fn shear(net: &Mikado, options: &NewtonOptions, most: usize) -> (Vec<usize>, System, Vec<f64>) {
    let (mut system, mut u) = net.system().unwrap();
    let steps = net.run(&mut system, &mut u, options).unwrap();
    assert_eq!(steps.len(), 10, "{steps:?}");
    let mut iterations = Vec::new();
    for s in &steps {
        let its = match &s.outcome {
            Ok(r) => r.iterations,
            // a floppy network relaxed below what f64 resolves
            Err(SolveError::Unresolved { iteration, .. }) => *iteration,
            Err(e) => panic!("step {}: {e}", s.step),
        };
        iterations.push(its);
    }
    assert!(
        iterations.iter().all(|&k| k <= most),
        "iterations a step {iterations:?} (at most {most} asked)"
    );
    (iterations, system, u)
}

/// The sparse inertia at `u` equals the dense count at its threshold, and
/// the threshold lies in a gap of the spectrum: at least 10³ between the
/// zero eigenvalues and τ and 10 between τ and the next.
fn inertia_matches_dense(system: &mut System, u: &[f64], zero: usize) -> Inertia {
    let inertia = system.inertia(u).unwrap();
    let ev = dense_eigenvalues(system, u);
    let tau = inertia.tolerance;
    let dense_zero = ev.iter().filter(|l| l.abs() <= tau).count();
    let dense_negative = ev.iter().filter(|&&l| l < -tau).count();
    assert_eq!(
        (inertia.negative, inertia.zero, inertia.positive),
        (
            dense_negative,
            dense_zero,
            ev.len() - dense_zero - dense_negative
        ),
        "{inertia:?}"
    );
    assert_eq!(inertia.zero, zero, "{inertia:?}");
    let largest_zero = ev[..dense_zero].iter().fold(0.0f64, |m, l| m.max(l.abs()));
    let next = ev[dense_zero];
    assert!(
        largest_zero <= 1e-3 * tau && next >= 10.0 * tau,
        "zero eigenvalues up to {largest_zero:.2e}, τ = {tau:.2e}, next {next:.2e}"
    );
    inertia
}

/// Stretching only: the shear is taken by zero modes (energy ≤ 10⁻²⁰ at
/// every step) and the trust region ends each step floppy in ≤ 30
/// iterations (measured 16–18; the line search 11–12, every iteration
/// shifted); the sheared state has 982 zero modes, as the dense
/// eigenvalues say (below 3.3·10⁻¹², the next 2.4·10⁻²).
#[test]
fn a_floppy_mikado_network_ends_each_step_floppy_with_its_zero_modes_counted() {
    sheared_stays_a_mechanism(0.0, 30, 982);
}

/// With bending κ = 10⁻³ the trust region ends each step in ≤ 30
/// iterations (measured 28–30: at the limit on two steps, since a solve
/// starting indefinite with a gradient that misses the lowest eigenvector
/// first steps along it; the line search takes 38–43, so it is held to
/// its 50 only), the network still a mechanism (energy ≤ 10⁻²⁰)
/// with 110 zero modes, the dense eigenvalues below 1.7·10⁻¹⁴ and the
/// next at 2.8·10⁻⁶.
#[test]
fn a_mikado_network_with_bending_is_sheared_by_the_trust_region_in_thirty_iterations_a_step() {
    sheared_stays_a_mechanism(1e-3, 50, 110);
}

/// The network with bending `kappa` sheared by the trust region in ≤ 30
/// iterations a step and by the line search in ≤ `line_search_limit`; the
/// trust region's state a mechanism (energy ≤ 10⁻²⁰) with `zero_modes`
/// zero modes, as the dense eigenvalues count them.
fn sheared_stays_a_mechanism(kappa: f64, line_search_limit: usize, zero_modes: usize) {
    let net = network(kappa);
    let trust = NewtonOptions {
        trust_region: Some(TrustRegion::default()),
        ..NewtonOptions::default()
    };
    let (iterations, mut system, u) = shear(&net, &trust, 30);
    println!("trust region: {iterations:?}");
    assert!(system.energy(&u).abs() <= 1e-20, "{}", system.energy(&u));
    let (line_search, _, _) = shear(&net, &NewtonOptions::default(), line_search_limit);
    println!("line search: {line_search:?}");
    inertia_matches_dense(&mut system, &u, zero_modes);
}

/// The inertia's threshold and counts are invariant under a rigid rotation
/// of the geometry and follow a uniform scaling of the stiffness: the
/// unsheared network with bending, rotated by 0.7 rad and translated by
/// (10³, −500), has the same counts and τ to 1e-9 (the rest lengths of
/// bars down to 10⁻² carry the translated coordinates' round-off, 10⁻¹³
/// of 10³); with EA and κ × 10³, the same counts and τ × 10³ to 1e-12.
#[test]
fn the_inertia_is_invariant_under_rotation_and_stiffness_scale() {
    let net = network(1e-3);
    let (mut system, u) = net.system().unwrap();
    let plain = system.inertia(&u).unwrap();
    assert!(plain.zero > 0 && plain.negative == 0, "{plain:?}");
    let mut moved = net.clone();
    let (s, c) = 0.7f64.sin_cos();
    for p in &mut moved.nodes {
        *p = [c * p[0] - s * p[1] + 1e3, s * p[0] + c * p[1] - 500.0];
    }
    let (mut system, u) = moved.system().unwrap();
    let rotated = system.inertia(&u).unwrap();
    assert_eq!(
        (rotated.negative, rotated.zero, rotated.positive),
        (plain.negative, plain.zero, plain.positive)
    );
    let gap = (rotated.tolerance / plain.tolerance - 1.0).abs();
    assert!(gap <= 1e-9, "τ {} → {}", plain.tolerance, rotated.tolerance);
    let mut stiff = net.clone();
    stiff.options.stiffness *= 1e3;
    stiff.options.bending *= 1e3;
    let (mut system, u) = stiff.system().unwrap();
    let scaled = system.inertia(&u).unwrap();
    assert_eq!(
        (scaled.negative, scaled.zero, scaled.positive),
        (plain.negative, plain.zero, plain.positive)
    );
    assert!((scaled.tolerance / plain.tolerance / 1e3 - 1.0).abs() <= 1e-12);
}
