//! The element framework's claims: closed-form bar, quadratic Newton,
//! indefinite tangents handled, divergence reported as typed errors.

mod support;
use support::max_abs_diff;

use approx::{abs_diff_eq, relative_eq};
use monolayer::elements::law::Material;
use monolayer::network::{Bar, BarNetwork, BarNetworkN};
use monolayer::prelude::*;
use monolayer::solver::{ForceScale, FullStep, Newton, SparseLdlt};

/// One bar along x, node 0 pinned, node 1 on a roller (y held), end force F.
fn single_bar(k: f64, rest: f64, force: f64) -> BarNetwork {
    single_bar_of(Material::Elastic, k, rest, force)
}

/// [`single_bar`] of the law `material`.
fn single_bar_of(material: Material, k: f64, rest: f64, force: f64) -> BarNetwork {
    let mut net = BarNetwork::default();
    net.node(0.0, 0.0);
    net.node(rest, 0.0);
    net.bars.push(Bar {
        i: 0,
        j: 1,
        k,
        rest: Some(rest),
        material,
    });
    net.pin(0).hold(1, 1).load(1, [force, 0.0]);
    net
}

#[test]
fn single_bar_reaches_the_closed_form_length() {
    for (k, rest, force) in [
        (1.0, 1.0, 0.3),
        (10.0, 2.5, -1.7),
        (0.05, 0.7, 0.01),
        (3.0, 1.0, 2.0),
    ] {
        let net = single_bar(k, rest, force);
        let mut sys = net.system().unwrap();
        let mut u = net.state();
        let options = NewtonOptions {
            tolerances: Tolerances {
                force_scale: ForceScale::Fixed(k),
                length_scale: rest,
                ..Tolerances::source()
            },
            ..Default::default()
        };
        let report = sys.solve(&mut u, &options, &mut ()).unwrap();
        let l = u[2] - u[0];
        let exact = rest + force * rest * rest / k;
        assert!(
            relative_eq!(l, exact, max_relative = 1e-10),
            "k={k} L={rest} F={force}: l={l} exact={exact}"
        );
        assert!(report.iterations <= 8, "{report:?}");
        // the reaction at the pin balances the load
        let r = sys.residual(&u);
        assert!(
            abs_diff_eq!(r[0], -force, epsilon = 1e-10 * force.abs().max(1.0)),
            "reaction {}",
            r[0]
        );
    }
}

#[test]
fn newton_converges_quadratically_on_a_truss() {
    let mut truss = BarNetwork::pratt_truss(6, 1.0, 100.0);
    // a heavy load at mid-span: finite rotations, a genuinely nonlinear solve
    truss.load(3 + 7, [0.0, -2.0]);
    let mut sys = truss.system().unwrap();
    let mut u = truss.state();
    let mut log: Vec<Iteration> = Vec::new();
    let report = sys
        .solve(&mut u, &NewtonOptions::default(), &mut log)
        .unwrap();
    assert!(report.residual_norm <= 1e-10);
    assert!(report.iterations >= 3, "too easy to show a rate: {log:?}");
    // asymptotic regime: residual below 1 (load 25) and above round-off
    let r: Vec<f64> = log.iter().map(|it| it.residual_norm).collect();
    let mut checked = 0;
    for w in r.windows(2) {
        if w[0] < 1.0 && w[1] > 1e-12 {
            let c = w[1] / (w[0] * w[0]);
            assert!(
                c < 10.0,
                "not quadratic: ‖g‖ {} → {} (C = {c}); log {r:?}",
                w[0],
                w[1]
            );
            checked += 1;
        }
    }
    assert!(checked >= 1, "no pair in the asymptotic regime: {r:?}");
    // every step was a full Newton step on a positive-definite tangent
    assert!(log.iter().all(|it| it.shift == 0.0));
}

/// `keep_factorization_from` gates modified Newton by size: below that
/// many unknowns the solve is full Newton's (every iteration factorises,
/// the same iterates), from it a factorisation is kept.
#[test]
fn modified_newton_runs_only_from_its_size() {
    let mut truss = BarNetwork::pratt_truss(6, 1.0, 100.0);
    truss.load(3 + 7, [0.0, -2.0]);
    let unknowns = truss.system().unwrap().assembler().free().len();
    let solve = |keep: Option<f64>, from: usize| {
        let mut sys = truss.system().unwrap();
        let mut u = truss.state();
        let options = NewtonOptions {
            keep_factorization: keep,
            keep_factorization_from: from,
            max_iterations: 200,
            ..Default::default()
        };
        let report = sys.solve(&mut u, &options, &mut ()).unwrap();
        (u, report)
    };
    let (full, full_report) = solve(None, 0);
    let (below, below_report) = solve(Some(0.25), unknowns + 1);
    assert_eq!(
        below, full,
        "below its size, modified Newton is full Newton"
    );
    assert_eq!(below_report, full_report);
    let (_, from_report) = solve(Some(0.25), unknowns);
    assert!(
        from_report.factorizations < from_report.iterations,
        "{from_report:?}"
    );
}

/// Modified Newton (a kept factorisation) reaches full Newton's state on
/// the heavily loaded truss with fewer factorisations than iterations.
#[test]
fn modified_newton_reaches_the_full_newton_state_with_fewer_factorisations() {
    let mut truss = BarNetwork::pratt_truss(6, 1.0, 100.0);
    truss.load(3 + 7, [0.0, -2.0]);
    let solve = |keep: Option<f64>| {
        let mut sys = truss.system().unwrap();
        let mut u = truss.state();
        let options = NewtonOptions {
            keep_factorization: keep,
            max_iterations: 200,
            ..Default::default()
        };
        let mut log: Vec<Iteration> = Vec::new();
        let report = sys.solve(&mut u, &options, &mut log).unwrap();
        (u, report, log)
    };
    let (full, full_report, _) = solve(None);
    assert_eq!(full_report.factorizations, full_report.iterations);
    for c in [0.01, 0.25, 0.9] {
        let (kept, report, log) = solve(Some(c));
        let diff = max_abs_diff(&kept, &full);
        assert!(diff < 1e-9, "c = {c}: states differ by {diff}");
        // the default test: relative to the gross force
        let scale = report.force_scale.expect("a model reports its gross force");
        assert!(report.residual_norm <= 1e-10 * scale, "{report:?}");
        assert!(
            report.factorizations < report.iterations,
            "c = {c}: no factorisation kept: {report:?}"
        );
        eprintln!(
            "c = {c}: {} iterations, {} factorisations (full: {})",
            report.iterations, report.factorizations, full_report.iterations
        );
        assert_eq!(log.len(), report.iterations + 1);
    }
}

/// Von Mises truss: two bars from (±1, 0) to an apex at (0, h); a downward
/// load beyond the snap-through limit passes through an indefinite tangent.
#[test]
fn indefinite_tangent_snap_through_is_handled_by_the_shift() {
    // full Newton, and modified Newton through the same indefinite start
    for keep in [None, Some(0.25)] {
        let (h, k, p) = (0.5, 1.0, 0.5);
        let mut net = BarNetwork::default();
        net.node(-1.0, 0.0);
        net.node(1.0, 0.0);
        let apex = net.node(0.0, h);
        let rest = (1.0f64 + h * h).sqrt();
        net.bars.push(Bar {
            i: 0,
            j: apex,
            k,
            rest: Some(rest),
            material: Material::Elastic,
        });
        net.bars.push(Bar {
            i: 1,
            j: apex,
            k,
            rest: Some(rest),
            material: Material::Elastic,
        });
        net.pin(0).pin(1).hold(apex, 0).load(apex, [0.0, -p]);
        let mut sys = net.system().unwrap();
        // start flat: both bars compressed, the apex's vertical stiffness
        // 2 t/l < 0 — the tangent is negative definite there
        let mut u = net.state();
        u[5] = 0.0;
        let mut log: Vec<Iteration> = Vec::new();
        let options = NewtonOptions {
            keep_factorization: keep,
            ..Default::default()
        };
        let report = sys.solve(&mut u, &options, &mut log).unwrap();
        assert!(
            report.shifted_iterations >= 1,
            "expected the fallback: {log:?}"
        );
        // the equilibrium reached: 2 k (l/L − 1)/L · (y/l) = −p with l = √(1+y²)
        let y = u[5];
        let l = (1.0 + y * y).sqrt();
        let f = 2.0 * k * (l / rest - 1.0) / rest * (y / l) + p;
        assert!(
            abs_diff_eq!(f, 0.0, epsilon = 1e-10),
            "not in equilibrium: {f}"
        );
        assert!(y < -h, "expected the inverted (snapped) state, y = {y}");
        // and it is a stable one: the final tangent is positive definite
        // (modified Newton may end on a kept, older factorisation)
        if keep.is_none() {
            assert_eq!(log.last().unwrap().shift, 0.0);
        }
    }
}

/// The von Mises truss of the snap-through test under a load small enough
/// (`p = 0.01`) for three equilibria of the apex height `y`: two stable
/// ones (`y ≈ −0.529`, `y ≈ 0.466`) and an unstable one between them
/// (`y ≈ 0.0537`, where the tangent is negative). Returns the network and
/// the equilibrium residual `dW/dy` at `y`.
fn three_equilibria_truss() -> (BarNetwork, impl Fn(f64) -> f64) {
    let (h, k, p) = (0.5, 1.0, 0.01);
    let mut net = BarNetwork::default();
    net.node(-1.0, 0.0);
    net.node(1.0, 0.0);
    let apex = net.node(0.0, h);
    let rest = (1.0f64 + h * h).sqrt();
    for end in [0, 1] {
        net.bars.push(Bar {
            i: end,
            j: apex,
            k,
            rest: Some(rest),
            material: Material::Elastic,
        });
    }
    net.pin(0).pin(1).hold(apex, 0).load(apex, [0.0, -p]);
    let residual = move |y: f64| {
        let l = (1.0 + y * y).sqrt();
        2.0 * k * (l / rest - 1.0) / rest * (y / l) + p
    };
    (net, residual)
}

#[test]
fn an_indefinite_solver_through_the_seam_reaches_the_unstable_equilibrium() {
    // the seam's alternative linear solver: LBLᵀ takes the true Newton step
    // on the negative tangent, the default (Cholesky, shifted; Armijo)
    // descends to a stable state from the same start
    let (net, residual) = three_equilibria_truss();
    let start = {
        let mut u = net.state();
        u[5] = 0.08;
        u
    };
    let mut sys = net.system().unwrap();
    let ldlt = SparseLdlt::new(sys.assembler().pattern()).unwrap();
    let mut plain = Newton::new(ldlt).with_line_search(FullStep);
    let mut u = start.clone();
    let report = sys.solve_with(&mut u, &mut plain, &mut ()).unwrap();
    assert!(
        abs_diff_eq!(residual(u[5]), 0.0, epsilon = 1e-12) && (0.05..0.06).contains(&u[5]),
        "expected the unstable equilibrium y ≈ 0.0537, got y = {} ({report:?})",
        u[5]
    );
    assert_eq!(report.negative_eigenvalues, Some(1), "{report:?}");
    assert_eq!(report.shifted_iterations, 0, "{report:?}");
    let mut u = start;
    let report = sys
        .solve(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap();
    assert!(
        abs_diff_eq!(residual(u[5]), 0.0, epsilon = 1e-12) && !(0.0..0.1).contains(&u[5]),
        "the default should leave the unstable state: y = {} ({report:?})",
        u[5]
    );
}

#[test]
fn a_step_test_alone_converges_to_the_closed_form() {
    let (k, rest, force) = (3.0, 1.5, 0.4);
    let net = single_bar(k, rest, force);
    let mut sys = net.system().unwrap();
    let mut u = net.state();
    let options = NewtonOptions {
        tolerances: Tolerances {
            residual: None,
            step: Some(1e-12),
            ..Tolerances::default()
        },
        ..Default::default()
    };
    let report = sys.solve(&mut u, &options, &mut ()).unwrap();
    assert_eq!(report.stop, Stop::Converged, "{report:?}");
    let exact = rest + force * rest * rest / k;
    let l = u[2] - u[0];
    assert!(
        relative_eq!(l, exact, max_relative = 1e-12),
        "l = {l}, exact {exact}, {report:?}"
    );
}

#[test]
fn a_round_off_floor_is_an_equilibrium_only_while_the_forces_are_resolved() {
    // a stiff bar (k = 10⁶ on unit coordinates): the relative 10⁻¹⁰ lies
    // below the round-off of the residual; Newton stops at the floor with
    // the tension right to 10⁻⁸
    let force = 0.1;
    let net = single_bar(1e6, 1.0, force);
    let mut sys = net.build().unwrap();
    let mut u = net.state();
    let report = sys
        .system
        .solve(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap();
    assert_eq!(report.stop, Stop::RoundOffFloor, "{report:?}");
    assert!(relative_eq!(
        sys.tensions(&u)[0],
        force,
        max_relative = 1e-8
    ));
    // k = 10¹⁵: the coordinates' round-off times the stiffness (0.2)
    // exceeds the load, the floor is no equilibrium of it
    for k in [1e13, 1e15] {
        let net = single_bar(k, 1.0, force);
        let mut sys = net.system().unwrap();
        let mut u = net.state();
        let error = sys
            .solve(&mut u, &NewtonOptions::default(), &mut ())
            .unwrap_err();
        assert!(
            matches!(error, SolveError::Unresolved { residual, gross, .. } if residual > monolayer::solver::RESOLVED * gross),
            "k = {k}: {error:?}"
        );
        assert!(error.to_string().contains("rescale"), "{error}");
    }
}

#[test]
fn an_unbounded_energy_is_a_typed_error_not_a_panic() {
    // a free node pulled by a load with nothing to hold it
    let mut net = BarNetwork::default();
    net.node(0.0, 0.0);
    net.hold(0, 1).load(0, [1.0, 0.0]);
    let mut sys = net.system().unwrap();
    let mut u = net.state();
    let options = NewtonOptions {
        max_iterations: 20,
        ..Default::default()
    };
    // refused before any iteration: the load along the free x translation
    // is the same at every state (issue 37)
    match sys.solve(&mut u, &options, &mut ()) {
        Err(e @ SolveError::Unsupported { .. }) => {
            assert!(e.to_string().contains("along x"), "{e}");
        }
        other => panic!("expected a typed failure, got {other:?}"),
    }
    assert!(u.iter().all(|x| x.is_finite()));
}

#[test]
fn a_zero_length_bar_is_a_typed_error() {
    let mut net = BarNetwork::default();
    net.node(0.0, 0.0);
    net.node(0.0, 0.0);
    net.bars.push(Bar {
        i: 0,
        j: 1,
        k: 1.0,
        rest: Some(1.0),
        material: Material::Elastic,
    });
    net.pin(0);
    let mut sys = net.system().unwrap();
    let mut u = net.state();
    let err = sys
        .solve(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap_err();
    assert!(matches!(err, SolveError::NonFinite { .. }), "{err}");
    assert!(err.to_string().contains("non-finite"));
}

/// A bar law's parameters are checked when the system is built: a NaN
/// stiffness is refused there, naming the bar, before any solve.
#[test]
fn a_nan_parameter_is_refused_when_the_system_is_built() {
    let mut net = single_bar(f64::NAN, 1.0, 0.1);
    net.loads.clear();
    let err = net.system().err().expect("a NaN stiffness is refused");
    assert!(
        matches!(err, monolayer::system::SetupError::Law { bar: 0, .. }),
        "{err}"
    );
    assert!(err.to_string().starts_with("bar 0: "), "{err}");
}

#[test]
fn bad_connectivity_is_an_error() {
    let mut set = ElementSet::new("bars");
    let bar = NodalBar::new(Elastic::new(1.0, 1.0));
    assert!(set.push(bar.clone(), &[0, 1, 2]).is_err());
    assert!(set.push(bar.clone(), &[0, 1, 0, 3]).is_err());
    set.push(bar, &[0, 1, 2, 9]).unwrap();
    let mut model = Model::new(DofMap::planar(2));
    assert!(model.add(set).is_err());
    let other = DofMap::planar(3).constraints();
    assert!(System::new(Model::new(DofMap::planar(2)), other).is_err());
}

#[test]
fn all_evaluation_paths_give_the_same_solution() {
    let mut truss = BarNetwork::pratt_truss(4, 1.0, 10.0);
    truss.load(2 + 5, [1.0, -3.0]);
    let mut reference = None;
    for path in [EvalPath::Fast, EvalPath::Ad, EvalPath::FullAd] {
        let mut sys = truss.system().unwrap();
        sys.assembler_mut().path = path;
        let mut u = truss.state();
        sys.solve(&mut u, &NewtonOptions::default(), &mut ())
            .unwrap();
        match &reference {
            None => reference = Some(u),
            Some(r) => {
                let d = max_abs_diff(r, &u);
                assert!(d < 1e-12, "{path:?} differs by {d}");
            }
        }
    }
}

/// A tripod of three legs from pinned feet to a loaded apex is statically
/// determinate: the solved tensions equal the apex's statics at its final
/// position to 1e-10 of the load, and the feet's reactions carry the load
/// to 1e-12 (the example `truss3d` prints the same case).
#[test]
fn a_tripod_matches_its_statics() {
    use monolayer::elements::nalgebra::{Matrix3, Vector3};
    let mut tripod = BarNetwork3::default();
    let feet = [
        tripod.add_node([1.0, 0.0, 0.0]),
        tripod.add_node([-0.6, 0.9, 0.0]),
        tripod.add_node([-0.3, -1.1, 0.0]),
    ];
    let apex = tripod.add_node([0.1, 0.05, 1.5]);
    for &f in &feet {
        tripod.bar(f, apex, 1e3).pin(f);
    }
    let load = Vector3::new(0.2, -0.1, -1.0);
    tripod.load(apex, load);
    let mut network = tripod.build().unwrap();
    let mut u = tripod.state();
    let report = network
        .system
        .solve(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap();
    assert_eq!(report.stop, Stop::Converged);
    let x = tripod.position(&u, apex);
    let e = Matrix3::from_columns(&feet.map(|f| (x - tripod.position(&u, f)).normalize()));
    let by_hand = e.try_inverse().unwrap() * load;
    let solved = network.tensions(&u);
    for (k, (&n, &t)) in by_hand.iter().zip(&solved).enumerate() {
        assert!(
            abs_diff_eq!(t, n, epsilon = 1e-10 * load.norm()),
            "leg {k}: {t} vs {n}"
        );
        assert!(t < 0.0, "a downward load compresses every leg");
    }
    let r = network.system.reactions(&u);
    let total = Vector3::from_column_slice(&r.total());
    assert!((total + load).norm() <= 1e-12 * load.norm(), "{total}");
    // each foot's residual (reaction) is its leg's pull, −t e
    for (k, &f) in feet.iter().enumerate() {
        let rf = Vector3::from_column_slice(&r.node(f));
        let along = -e.column(k) * solved[k];
        assert!((rf - along).norm() <= 1e-10, "foot {k}: {rf} vs {along}");
    }
}

/// Pinning node `i` of a network in space fixes exactly its DOFs
/// `3i, 3i + 1, 3i + 2`; holding one component fixes that DOF alone.
#[test]
fn pinning_a_node_in_space_fixes_exactly_its_three_dofs() {
    let mut net = BarNetwork3::default();
    for k in 0..5 {
        net.add_node([k as f64, 0.0, 0.0]);
    }
    net.bar(0, 1, 1.0)
        .bar(1, 2, 1.0)
        .bar(2, 3, 1.0)
        .bar(3, 4, 1.0);
    net.pin(3).hold(1, 2);
    let system = net.system().unwrap();
    let fixed: Vec<usize> = system.constraints().fixed_dofs().collect();
    assert_eq!(fixed, vec![5, 9, 10, 11]);
    assert_eq!(system.assembler().free().len(), 15 - 4);
}

/// Two sets of one name in a model, a set laid out for another layout,
/// and a handle of another model are refused.
#[test]
fn duplicate_names_and_foreign_handles_are_errors() {
    use monolayer::model::ConnectivityError;
    let dofs = DofMap::planar(2);
    let mut model = Model::new(dofs);
    let bars = || {
        let mut set = ElementSet::on("bars", &dofs);
        set.push_nodes(NodalBar::new(Elastic::new(1.0, 1.0)), &dofs, &[0, 1], &[])
            .unwrap();
        set
    };
    let h = model.add(bars()).unwrap();
    let e = model.add(bars()).unwrap_err();
    assert_eq!(e, ConnectivityError::DuplicateName("bars".into()));
    assert!(
        e.to_string().contains("already has a set named 'bars'"),
        "{e}"
    );
    let mut other = Model::new(dofs);
    assert!(other.get(h).is_none(), "a handle of another model");
    let spatial = DofMap::spatial(2);
    let e = other
        .add(ElementSet::<NodalLoad>::on("loads", &spatial))
        .unwrap_err();
    assert!(matches!(e, ConnectivityError::LayoutMismatch { .. }), "{e}");
    // a system owns its model: a changed model is a new system
    let system = System::new(model, dofs.constraints()).unwrap();
    let (mut model, constraints) = system.into_parts();
    let mut loads = ElementSet::on("loads", &dofs);
    loads
        .push_nodes(NodalLoad::new([1.0, 0.0]), &dofs, &[1], &[])
        .unwrap();
    model.add(loads).unwrap();
    let system = System::new(model, constraints).unwrap();
    assert_eq!(system.model().groups().len(), 2);
}

/// A random spring network on `points` in the unit box of `ℝ^D` with
/// `bars` (prestressed in tension: rest lengths 1–5 % short), the
/// nodes with `x < 0.05` and those with `x > 0.95` held after a 1 %
/// stretch in `x` — and the state, every node stretched affinely (a start
/// the prestress alone moves from).
fn pulled_network<const D: usize>(
    points: &[[f64; D]],
    bars: impl Iterator<Item = [u32; 2]>,
    seed: u64,
) -> (BarNetworkN<D>, Vec<f64>) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut net = BarNetworkN::<D>::default();
    for p in points {
        net.add_node(*p);
    }
    for [i, j] in bars {
        let (i, j) = (i as usize, j as usize);
        let l = (net.nodes[i] - net.nodes[j]).norm();
        net.bars.push(Bar {
            i,
            j,
            k: 1.0,
            rest: Some(l * (1.0 - rng.random_range(0.01..0.05))),
            material: Material::Elastic,
        });
    }
    for (i, p) in points.iter().enumerate() {
        if p[0] < 0.05 || p[0] > 0.95 {
            net.pin(i);
        }
    }
    let mut u = net.state();
    u.iter_mut().step_by(D).for_each(|x| *x *= 1.01);
    (net, u)
}

/// The default convergence test (relative to the gross force) is met at
/// scale: a 10⁵-bar random spring network in the plane and a 10⁴-bar one
/// in space converge with default options — where an absolute 1e-10 runs
/// into the residual's round-off (docs/FRAMEWORK.md, "Writing an element").
#[test]
fn large_random_networks_converge_with_default_options() {
    use monolayer::topology::Topology;
    use monolayer::topology::tetra::Tetrahedra;
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let planar: Vec<[f64; 2]> = (0..33_400)
        .map(|_| [rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)])
        .collect();
    let topology = Topology::build(&planar, 0.1).unwrap();
    let (net, mut u) = pulled_network(&planar, topology.edges().iter().map(|e| e.nodes), 1);
    let spatial: Vec<[f64; 3]> = (0..1_700)
        .map(|_| std::array::from_fn(|_| rng.random_range(0.0..1.0)))
        .collect();
    let tets = Tetrahedra::build(&spatial, 0.1).unwrap();
    let (net3, mut u3) = pulled_network(&spatial, tets.edges().iter().copied(), 2);
    let solve = |system: &mut System, u: &mut Vec<f64>, what: &str| {
        let report = system
            .solve(u, &NewtonOptions::default(), &mut ())
            .unwrap_or_else(|e| panic!("{what}: {e}"));
        eprintln!("{what}: {report:?}");
        let scale = report.force_scale.unwrap();
        assert!(report.residual_norm <= 1e-10 * scale, "{what}: {report:?}");
        assert_eq!(report.stop, Stop::Converged, "{what}");
        assert!(report.iterations <= 20, "{what}: {report:?}");
    };
    assert!(net.bars.len() >= 99_000, "{} bars", net.bars.len());
    solve(&mut net.system().unwrap(), &mut u, "2D, 10⁵ bars");
    assert!(net3.bars.len() >= 10_000, "{} bars", net3.bars.len());
    solve(&mut net3.system().unwrap(), &mut u3, "3D, 10⁴ bars");
}

/// A cable of 6 bars under vertical loads, its right end pulled in steps
/// of 0.05, every length scaled by `scale` (a bar's energy is `½ k ε²`:
/// its force scales as 1 / length, and the loads with it): the
/// largest coordinate error, against the next equilibrium, of the state
/// with the end moved alone and of the three predictors' states
/// (`predict_linear`; `predict_extrapolated` with one previous
/// equilibrium, the secant, and with two, the quadratic).
fn cable_predictions(scale: f64) -> [f64; 4] {
    let mut net = BarNetwork::default();
    for i in 0..7 {
        net.node(scale * i as f64, 0.0);
    }
    for i in 0..6 {
        net.bar(i, i + 1, 10.0);
    }
    net.pin(0).hold(6, 0).hold(6, 1);
    for i in 1..6 {
        net.load(i, [0.0, -1.0 / scale]);
    }
    let mut sys = net.system().unwrap();
    let mut u = net.state();
    let tight = NewtonOptions {
        tolerances: Tolerances {
            force_scale: ForceScale::Fixed(1.0 / scale),
            length_scale: scale,
            ..Tolerances::absolute(1e-13)
        },
        ..Default::default()
    };
    let mut path = Vec::new();
    for k in 0..5 {
        u[12] = scale * (6.3 + 0.05 * k as f64);
        sys.solve(&mut u, &tight, &mut ()).unwrap();
        path.push(u.clone());
    }
    let (start, next) = (&path[3], &path[4]);
    let mut moved = start.clone();
    moved[12] = next[12];
    let mut linear = moved.clone();
    assert!(sys.predict_linear(start, &mut linear));
    let mut secant = moved.clone();
    assert!(sys.predict_extrapolated(&path[2..3], start, &mut secant));
    let mut quadratic = moved.clone();
    let two = [path[2].clone(), path[1].clone()];
    assert!(sys.predict_extrapolated(&two, start, &mut quadratic));
    // the constrained DOFs stay where they were moved
    for x in [&linear, &secant, &quadratic] {
        assert_eq!((x[0], x[1], x[12], x[13]), (0.0, 0.0, next[12], 0.0));
    }
    [&moved, &linear, &secant, &quadratic].map(|x| max_abs_diff(x, next))
}

/// The load-step predictors of `System` on a geometrically nonlinear path
/// ([`cable_predictions`]): from the last equilibrium with the end moved
/// alone, the linearised response and the extrapolations of the path each
/// land closer to the next equilibrium, by a factor each (measured, the
/// largest coordinate's error: 3.9e-2 with the end moved alone, 3.0e-5
/// linear, 5.7e-5 secant, 6.7e-6 quadratic) — and the same factors in
/// other units (lengths ×10⁻⁵: the linearised response's difference step
/// is relative to the model's reach).
#[test]
fn the_load_step_predictors_land_next_to_the_next_equilibrium() {
    let [plain, linear, secant, quadratic] = cable_predictions(1.0);
    eprintln!(
        "errors: moved {plain:.2e}, linear {linear:.2e}, secant {secant:.2e}, quadratic {quadratic:.2e}"
    );
    assert!(linear < 0.005 * plain, "linear {linear} against {plain}");
    assert!(secant < 0.005 * plain, "secant {secant} against {plain}");
    assert!(
        quadratic < 0.25 * secant,
        "quadratic {quadratic} against {secant}"
    );
    let small = cable_predictions(1e-5);
    for (what, (a, b)) in ["plain", "linear", "secant", "quadratic"]
        .iter()
        .zip([plain, linear, secant, quadratic].iter().zip(small))
    {
        assert!(
            (b / 1e-5 - a).abs() <= 0.01 * a,
            "{what}: {a} at scale 1, {b} at scale 1e-5"
        );
    }
}

#[test]
fn a_rebuilt_network_goes_on_from_its_committed_history() {
    // a Maxwell bar creeping under a dead load; at step 4 a zero load is
    // added and the system rebuilt: the creep goes on as if nothing changed
    let creep = |rebuild_at: Option<usize>| {
        let mut net = single_bar_of(Material::Maxwell { eta: 5.0 }, 2.0, 1.0, 0.3);
        net.time_step = 0.25;
        let mut sys = net.build().unwrap();
        let mut u = net.state();
        let mut ends = Vec::new();
        for step in 0..6 {
            if Some(step) == rebuild_at {
                net.load(1, [0.0, 0.0]);
                sys = net.rebuild(&sys).unwrap();
            }
            sys.system
                .solve(&mut u, &NewtonOptions::default(), &mut ())
                .unwrap();
            sys.system.commit(&u);
            ends.push(u[2]);
        }
        ends
    };
    let (plain, rebuilt) = (creep(None), creep(Some(3)));
    assert!(plain.windows(2).all(|w| w[1] - w[0] > 0.01), "{plain:?}");
    assert!(
        max_abs_diff(&plain, &rebuilt) < 1e-12,
        "{plain:?} {rebuilt:?}"
    );
    // a network that lost a bar is not a continuation of its system
    let mut net = BarNetwork::pratt_truss(3, 1.0, 1.0);
    let sys = net.build().unwrap();
    net.bars.pop();
    assert!(matches!(
        net.rebuild(&sys),
        Err(monolayer::system::SetupError::NotAContinuation { .. })
    ));
}
