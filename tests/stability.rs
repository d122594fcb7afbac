//! Hard cases: each either converges to a physically sensible state or
//! returns a typed error naming the cause — never a panic, never NaN or
//! infinity in the state. Measured outcomes are tabulated in
//! `docs/STABILITY.md`.

use monolayer::elements::law::Material;
use monolayer::network::{Bar, BarNetwork};
use monolayer::prelude::*;
use monolayer::scenes::stretch::{SceneError, Stretch, run_stretch};
use monolayer::tissue::points::perturbed_grid;
use monolayer::tissue::{Network, Relaxed, Tissue, TissueSpec};

fn finite(u: &[f64]) -> bool {
    u.iter().all(|x| x.is_finite())
}

/// A stretch on a hand-built tissue: left side held in x, right side pulled
/// in x by `stretch` × width, the lowest left node pinned in y.
struct Pulled {
    tissue: Tissue,
    system: System,
    u0: Vec<f64>,
    right: Vec<usize>,
    width: f64,
}

impl Pulled {
    fn new(points: Vec<[f64; 2]>, spec: TissueSpec) -> Self {
        let tissue = Tissue::new(points, spec).unwrap();
        let (left, right) = (tissue.left_side(0.5), tissue.right_side(0.5));
        let mut c = tissue.no_constraints();
        left.iter().chain(&right).for_each(|&i| c.fix(2 * i));
        let pin = *left
            .iter()
            .min_by(|&&a, &&b| tissue.nodes[a][1].total_cmp(&tissue.nodes[b][1]))
            .unwrap();
        c.fix(2 * pin + 1);
        let xs = tissue.nodes.iter().map(|p| p[0]);
        let width = xs.clone().fold(f64::NEG_INFINITY, f64::max) - xs.fold(f64::INFINITY, f64::min);
        let system = System::new(tissue.build_model().unwrap(), c).unwrap();
        let u0 = tissue.initial_state();
        Self {
            tissue,
            system,
            u0,
            right,
            width,
        }
    }

    /// The state with the right side moved by `stretch × width`.
    fn loaded(&self, stretch: f64) -> Vec<f64> {
        let mut u = self.u0.clone();
        for &i in &self.right {
            u[2 * i] += stretch * self.width;
        }
        u
    }

    fn reaction(&self, u: &[f64]) -> f64 {
        self.tissue
            .reaction_x(&self.system.residual(u), &self.right)
    }

    /// ‖g‖₂ over the free DOFs.
    fn free_residual(&self, u: &[f64]) -> f64 {
        let g = self.system.residual(u);
        let c = &self.system.constraints;
        (0..g.len())
            .filter(|&d| !c.is_fixed(d))
            .map(|d| g[d] * g[d])
            .sum::<f64>()
            .sqrt()
    }
}

#[test]
fn coincident_nodes_are_a_typed_error() {
    let mut points = perturbed_grid(3, 0.1, 1);
    points[9] = points[4];
    let e = Tissue::new(points, TissueSpec::default())
        .err()
        .expect("coincident points must fail")
        .to_string();
    assert!(e.contains("coincident"), "{e}");
    assert!(e.contains('4') && e.contains('9'), "both indices: {e}");

    // a zero-length bar in a plain network: a non-finite residual, typed
    let mut net = BarNetwork::default();
    net.node(0.0, 0.0);
    net.node(0.0, 0.0);
    net.node(1.0, 0.0);
    net.bars.push(Bar {
        i: 0,
        j: 1,
        k: 1.0,
        rest: Some(1.0),
    });
    net.bars.push(Bar {
        i: 1,
        j: 2,
        k: 1.0,
        rest: Some(1.0),
    });
    net.supports.extend([(0, 0), (0, 1), (2, 1)]);
    let mut sys = net.system().unwrap();
    let mut u = net.state();
    let err = sys
        .solve(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap_err();
    assert!(matches!(err, SolveError::NonFinite { .. }), "{err}");
    assert!(finite(&u), "state must stay finite: {u:?}");
}

#[test]
fn bad_parameters_are_errors() {
    let active = Material::Active {
        gamma: 0.5,
        eps_c: 0.0,
    };
    let cases: Vec<(TissueSpec, &[&str])> = vec![
        (
            TissueSpec {
                nodal: Network::elastic(f64::NAN),
                ..Default::default()
            },
            &["nodal network, branch 1", "k"],
        ),
        (
            TissueSpec {
                nodal: Network::elastic(f64::INFINITY),
                ..Default::default()
            },
            &["nodal network, branch 1", "k"],
        ),
        (
            TissueSpec {
                vertex: Network::elastic(-1.0),
                ..Default::default()
            },
            &["vertex network, branch 1", "k"],
        ),
        (
            TissueSpec {
                area_penalty: -1.0,
                ..Default::default()
            },
            &["area_penalty"],
        ),
        (
            TissueSpec {
                xi_penalty: f64::NAN,
                ..Default::default()
            },
            &["xi_penalty"],
        ),
        (
            TissueSpec {
                nodal: Network::of(1.0, active),
                dt: 0.0,
                ..Default::default()
            },
            &["nodal network, branch 1", "dt"],
        ),
        (
            TissueSpec {
                nodal: Network::of(1.0, active),
                dt: -1.0,
                ..Default::default()
            },
            &["nodal network, branch 1", "dt"],
        ),
        (
            TissueSpec {
                nodal: Network::of(1.0, active),
                theta: 0.0,
                ..Default::default()
            },
            &["nodal network, branch 1", "theta"],
        ),
        (
            TissueSpec {
                nodal: Network::of(1.0, active),
                theta: 1.5,
                ..Default::default()
            },
            &["nodal network, branch 1", "theta"],
        ),
    ];
    for (spec, names) in cases {
        let e = Tissue::new(perturbed_grid(3, 0.1, 1), spec.clone())
            .err()
            .unwrap_or_else(|| panic!("must fail: {spec:?}"))
            .to_string();
        for name in names {
            assert!(e.contains(name), "{name} not named in: {e}");
        }
    }
}

/// Solves the 10 % pull on `points` and on `points + shift`; returns both
/// results, the largest displacement difference relative to the largest
/// displacement, and the relative reaction difference.
fn translated_pair(
    spec: &TissueSpec,
    shift: [f64; 2],
    options: &NewtonOptions,
) -> (
    Result<NewtonReport, SolveError>,
    Result<NewtonReport, SolveError>,
    f64,
    f64,
) {
    let points = perturbed_grid(4, 0.1, 1);
    let shifted: Vec<[f64; 2]> = points
        .iter()
        .map(|p| [p[0] + shift[0], p[1] + shift[1]])
        .collect();
    let solve = |pts: Vec<[f64; 2]>| {
        let mut p = Pulled::new(pts, spec.clone());
        let mut u = p.loaded(0.1);
        let result = p.system.solve(&mut u, options, &mut ());
        assert!(finite(&u), "non-finite state");
        let d: Vec<f64> = u.iter().zip(&p.u0).map(|(a, b)| a - b).collect();
        let r = p.reaction(&u);
        (result, d, r)
    };
    let (a, d0, r0) = solve(points);
    let (b, d1, r1) = solve(shifted);
    let max = d0.iter().map(|x| x.abs()).fold(0.0, f64::max);
    let diff = d0
        .iter()
        .zip(&d1)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / max;
    (a, b, diff, (r0 - r1).abs() / r0.abs())
}

/// A tissue translated by 10⁶ gives the same answer as the original to 1e-8
/// relative, with bars and with areas. (This test found that the shoelace
/// area from absolute coordinates lost ~1e-4 of a cell's area at 10⁶; the
/// area is now taken relative to a vertex of the ring.) The residual's own
/// round-off at coordinates of 10⁶ is ~1e-9, so the tolerance is scaled to
/// 1e-8 there.
#[test]
fn translated_tissue_gives_the_same_answer() {
    let shift = [1e6, -1e6];
    let default = NewtonOptions::default();
    let bars = TissueSpec {
        nodal: Network::elastic(1.0),
        vertex: Network::elastic(0.5),
        area_penalty: 0.0,
        ..Default::default()
    };
    let with_area = TissueSpec {
        area_penalty: 1.0,
        ..bars.clone()
    };
    for (name, spec) in [("bars", &bars), ("bars + areas", &with_area)] {
        for (tol_name, options) in [
            ("default 1e-10", default.clone()),
            (
                "scaled 1e-6",
                NewtonOptions {
                    residual_tol: 1e-6,
                    step_tol: 1e-6,
                    ..Default::default()
                },
            ),
        ] {
            let (a, b, diff, dr) = translated_pair(spec, shift, &options);
            eprintln!(
                "{name}, {tol_name}: original {a:?}; translated {b:?}; displacement rel diff {diff:.3e}; reaction rel diff {dr:.3e}"
            );
        }
    }
    // the translated run converges with the tolerance scaled to the
    // round-off of coordinates of 1e6, and agrees to 1e-8
    let scaled = NewtonOptions {
        residual_tol: 1e-8,
        step_tol: 1e-8,
        ..Default::default()
    };
    for (name, spec) in [("bars", &bars), ("bars + areas", &with_area)] {
        let (a, b, diff, dr) = translated_pair(spec, shift, &scaled);
        a.unwrap();
        b.unwrap_or_else(|e| panic!("{name}, translated: {e}"));
        assert!(diff < 1e-8, "{name}: displacements differ by {diff:e}");
        assert!(dr < 1e-8, "{name}: reactions differ by {dr:e}");
        // with the default absolute 1e-10 the translated run stalls just
        // above it, at the round-off of 1e6 coordinates, as a typed error
        let (_, b, _, _) = translated_pair(spec, shift, &default);
        match b {
            Ok(_) => {}
            Err(SolveError::NotConverged { residual, .. }) => {
                assert!(residual < 1e-8, "{name}: {residual:e}")
            }
            Err(e) => panic!("{name}, translated, default tolerance: {e}"),
        }
    }
}

#[test]
fn no_dirichlet_constraints_is_handled() {
    let tissue = Tissue::new(
        perturbed_grid(4, 0.1, 1),
        TissueSpec {
            area_penalty: 1.0,
            ..Default::default()
        },
    )
    .unwrap();
    let mut system = System::new(tissue.build_model().unwrap(), tissue.no_constraints()).unwrap();
    let mut u = tissue.initial_state();
    for (k, x) in u.iter_mut().enumerate() {
        *x += 0.05 * ((k as f64) * 1.3).sin();
    }
    let e_start = system.energy(&u);
    let mut log: Vec<Iteration> = Vec::new();
    let result = system.solve(&mut u, &NewtonOptions::default(), &mut log);
    assert!(finite(&u));
    let report = result.unwrap_or_else(|e| panic!("expected convergence, got {e}"));
    eprintln!(
        "no constraints: E {e_start:.3e} → {:.3e} in {} iterations ({} shifted)",
        report.energy, report.iterations, report.shifted_iterations
    );
    assert!(report.shifted_iterations >= 1, "rigid modes need the shift");
    // back to a stress-free configuration (up to a rigid motion)
    assert!(
        report.energy < 1e-18 * e_start.max(1.0) + 1e-20,
        "{report:?}"
    );
    let g = system.residual(&u);
    assert!(g.iter().map(|x| x * x).sum::<f64>().sqrt() <= 1e-10);
}

#[test]
fn stiff_penalties_converge() {
    // λ_A = 1e6 · max(k) on S5, default (absolute) tolerance
    let stiff = Stretch::s5(1.0, 0.1, 1e6);
    match run_stretch(&stiff) {
        Ok(run) => eprintln!(
            "λ_A = 1e6, default tolerance: converged, iterations {:?}",
            run.steps.iter().map(|s| s.iterations).collect::<Vec<_>>()
        ),
        Err(e) => {
            eprintln!("λ_A = 1e6, default tolerance: {e}");
            // FINDING: the energy's round-off (λ_A-scaled) hides the last
            // decrease; a typed error, not a panic
            assert!(
                matches!(
                    e,
                    SceneError::Solve {
                        source: SolveError::LineSearchFailed { .. }
                            | SolveError::NotConverged { .. },
                        ..
                    }
                ),
                "{e}"
            );
        }
    }
    // with the residual measured against the stiffest term and 200
    // iterations: converges (measured: max 57, total 687 over 60 steps)
    let mut scaled = stiff.clone();
    scaled.newton.force_scale = 1e6;
    scaled.newton.max_iterations = 200;
    match run_stretch(&scaled) {
        Ok(run) => {
            let iterations: Vec<usize> = run.steps.iter().map(|s| s.iterations).collect();
            let last = run.steps.last().unwrap();
            eprintln!(
                "λ_A = 1e6, force_scale 1e6: iterations max {} total {}; max area change {:.3e}; R = {}",
                iterations.iter().max().unwrap(),
                iterations.iter().sum::<usize>(),
                last.max_area_change,
                last.reaction
            );
            assert!(finite(&run.state));
            assert!(last.max_area_change < 1e-4, "{}", last.max_area_change);
        }
        Err(e) => {
            // measured: converges (max 57 iterations in a step)
            panic!("λ_A = 1e6, force_scale 1e6, 200 iterations: {e}");
        }
    }

    // tissue-boundary ξ relaxed with λ_ξ = 1e-8
    let mut s = Stretch::s5(1.0, 0.1, 5.0);
    s.spec.relaxed = Relaxed::TissueBoundary;
    s.spec.xi_penalty = 1e-8;
    s.newton.max_iterations = 200;
    let run = run_stretch(&s).unwrap_or_else(|e| panic!("{e}"));
    let iterations: Vec<usize> = run.steps.iter().map(|s| s.iterations).collect();
    let last = run.steps.last().unwrap();
    eprintln!(
        "λ_ξ = 1e-8: iterations max {} total {}; R = {}; E_V(boundary) = {:.3e}",
        iterations.iter().max().unwrap(),
        iterations.iter().sum::<usize>(),
        last.reaction,
        last.e_vertex_boundary
    );
    assert!(finite(&run.state));
    assert!(last.reaction > 0.0);
}

#[test]
fn large_single_step_stretch() {
    let mut s = Stretch::s5(1.0, 0.1, 0.0);
    s.steps = 1;
    s.stretch = 1.0;
    let one = run_stretch(&s);
    match &one {
        Ok(run) => {
            assert!(finite(&run.state));
            eprintln!(
                "100 % in 1 step: converged in {} iterations, R = {}",
                run.steps[0].iterations, run.steps[0].reaction
            );
        }
        Err(e) => eprintln!("100 % in 1 step: {e}"),
    }
    s.steps = 10;
    let ten = run_stretch(&s).unwrap_or_else(|e| panic!("10 steps: {e}"));
    assert!(finite(&ten.state));
    let r: Vec<f64> = ten.steps.iter().map(|s| s.reaction).collect();
    eprintln!(
        "100 % in 10 steps: iterations {:?}, R = {r:?}",
        ten.steps.iter().map(|s| s.iterations).collect::<Vec<_>>()
    );
    assert!(r.windows(2).all(|w| w[1] > w[0]), "{r:?}");
    // the end state does not depend on the path for an elastic tissue
    if let Ok(one) = one {
        let a = one.steps[0].reaction;
        let b = *r.last().unwrap();
        assert!(
            (a - b).abs() < 1e-6 * b.abs(),
            "1 step R={a}, 10 steps R={b}"
        );
    }
}

/// splitmix64
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn proptest_random_tissues_and_loads() {
    let (mut converged, mut failed) = (0, Vec::new());
    for seed in 0..30u64 {
        let mut rng = Rng(seed);
        let n = 2 + (rng.next() % 5) as usize;
        let amplitude = rng.uniform(0.0, 0.3);
        let kd = 10f64.powf(rng.uniform(-3.0, 3.0));
        let kv = 10f64.powf(rng.uniform(-3.0, 3.0));
        let la = if rng.next().is_multiple_of(2) {
            0.0
        } else {
            10f64.powf(rng.uniform(-3.0, 3.0))
        };
        let stretch = rng.uniform(-0.3, 0.5);
        let spec = TissueSpec {
            nodal: Network::elastic(kd),
            vertex: Network::elastic(kv),
            area_penalty: la,
            ..Default::default()
        };
        let case = format!(
            "seed {seed}: n={n} amp={amplitude:.3} kD={kd:.2e} kV={kv:.2e} λA={la:.2e} stretch={stretch:.3}"
        );
        let mut p = Pulled::new(perturbed_grid(n, amplitude, seed), spec);
        let mut u = p.loaded(stretch);
        let options = NewtonOptions {
            force_scale: kd.max(kv).max(la),
            max_iterations: 100,
            ..Default::default()
        };
        let mut log: Vec<Iteration> = Vec::new();
        let result = p.system.solve(&mut u, &options, &mut log);
        assert!(finite(&u), "{case}: non-finite state");
        for w in log.windows(2) {
            let slack = 1e-12 * w[0].energy.abs();
            assert!(
                w[1].energy <= w[0].energy + slack,
                "{case}: energy rose {} → {} at iteration {}",
                w[0].energy,
                w[1].energy,
                w[1].iteration
            );
        }
        match result {
            Ok(report) => {
                let g = p.free_residual(&u);
                let tol = options.residual_tol * options.force_scale;
                assert!(g <= tol, "{case}: converged but ‖g‖ = {g:e} > {tol:e}");
                assert!(report.energy.is_finite() && report.energy >= 0.0);
                converged += 1;
                eprintln!("{case}: {} iterations", report.iterations);
            }
            Err(e) => {
                eprintln!("{case}: {e}");
                failed.push(format!("{case}: {e}"));
            }
        }
    }
    eprintln!("random: {converged}/30 converged; failures {failed:#?}");
    assert!(converged >= 25, "{failed:#?}");
}

/// A node with more neighbours than an area element can hold (a fan of 40
/// points around a centre) is a typed error, not a panic.
#[test]
fn a_cell_too_large_for_its_element_is_a_typed_error() {
    let mut points = vec![[0.0, 0.0]];
    for k in 0..40 {
        let t = k as f64 * std::f64::consts::TAU / 40.0;
        points.push([t.cos(), t.sin()]);
    }
    // an outer ring keeps the fan's nodes interior to the filtered mesh
    for k in 0..40 {
        let t = (k as f64 + 0.5) * std::f64::consts::TAU / 40.0;
        points.push([1.3 * t.cos(), 1.3 * t.sin()]);
    }
    let spec = TissueSpec {
        area_penalty: 1.0,
        relaxed: monolayer::tissue::Relaxed::All,
        ..Default::default()
    };
    let tissue = Tissue::new(points, spec).unwrap();
    let err = tissue
        .build_model()
        .err()
        .expect("the centre cell has 40 neighbours");
    assert!(
        err.to_string().contains("more than an area element holds"),
        "{err}"
    );
}
