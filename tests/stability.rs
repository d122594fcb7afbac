//! Hard cases: each either converges to a physically sensible state or
//! returns a typed error naming the cause — never a panic, never NaN or
//! infinity in the state. Measured outcomes are tabulated in
//! `docs/STABILITY.md`.

mod support;
use support::max_abs_diff;

use approx::{abs_diff_eq, assert_abs_diff_eq, assert_relative_eq, relative_eq};
use monolayer::elements::law::{Active, AnyLaw, Material, PowerLaw};
use monolayer::network::{Bar, BarNetwork};
use monolayer::pipeline::{Remodel, SceneError};
use monolayer::prelude::*;
use monolayer::remodel::{
    EquilibriumMap, MapNetworks, MapTargets, MapVariant, RestPolicy, map_rest_lengths,
};
use monolayer::scenes::single_bar::hold_bar;
use monolayer::scenes::stretch::{Stretch, run_stretch, run_stretch_with};
use monolayer::solver::{Armijo, ForceScale};
use monolayer::tissue::points::perturbed_grid;
use monolayer::tissue::{Network, Relaxed, Tissue, TissueSpec, Wound, WoundPart};
use monolayer::topology::{Topology, triangle_quality};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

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
        Self::from_tissue(Tissue::new(points, spec).unwrap())
    }

    fn from_tissue(mut tissue: Tissue) -> Self {
        let (left, right) = (tissue.left_side(0.5), tissue.right_side(0.5));
        let mut c = tissue.no_constraints();
        left.iter()
            .chain(&right)
            .for_each(|&i| c.fix_component(i, 0));
        let pin = *left
            .iter()
            .min_by(|&&a, &&b| tissue.nodes[a][1].total_cmp(&tissue.nodes[b][1]))
            .unwrap();
        c.fix_component(pin, 1);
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
            u[self.tissue.dofs.node(i, 0)] += stretch * self.width;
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
        let c = self.system.constraints();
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
        material: Material::Elastic,
    });
    net.bars.push(Bar {
        i: 1,
        j: 2,
        k: 1.0,
        rest: Some(1.0),
        material: Material::Elastic,
    });
    net.pin(0).hold(2, 1);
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
    let diff = max_abs_diff(&d0, &d1) / max;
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
    // the source's absolute 1e-10 (the library default is relative)
    let default = NewtonOptions::source();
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
                    tolerances: Tolerances::absolute(1e-6),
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
        tolerances: Tolerances::absolute(1e-8),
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
    let mut tissue = Tissue::new(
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
    scaled.newton.tolerances.force_scale = ForceScale::Fixed(1e6);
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
            relative_eq!(a, b, max_relative = 1e-6),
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
    let mut tissue = Tissue::new(points, spec).unwrap();
    let err = tissue
        .build_model()
        .err()
        .expect("the centre cell has 40 neighbours");
    assert!(
        err.to_string().contains("more than an area element holds"),
        "{err}"
    );
}

/// Twice the signed area of triangle `t` of `tissue` in state `u`
/// (positive: counter-clockwise, as built).
fn signed_area2(tissue: &Tissue, u: &[f64], t: usize) -> f64 {
    let [a, b, c] = tissue.topology.triangles()[t].map(|n| 2 * n as usize);
    (u[b] - u[a]) * (u[c + 1] - u[a + 1]) - (u[b + 1] - u[a + 1]) * (u[c] - u[a])
}

/// Triangles of `tissue` inverted (clockwise) in state `u`.
fn inverted(tissue: &Tissue, u: &[f64]) -> usize {
    (0..tissue.topology.triangles().len())
        .filter(|&t| signed_area2(tissue, u, t) <= 0.0)
        .count()
}

/// The smallest quality `q = 2r/R` of a triangle of `tissue` in state `u`.
fn min_quality(tissue: &Tissue, u: &[f64]) -> f64 {
    tissue
        .topology
        .triangles()
        .iter()
        .map(|t| {
            let p = |n: u32| [u[2 * n as usize], u[2 * n as usize + 1]];
            triangle_quality(p(t[0]), p(t[1]), p(t[2]))
        })
        .fold(1.0, f64::min)
}

/// Nearly degenerate triangles (q < 0.01) in the reference configuration.
/// (a) A node pushed almost onto the opposite edge of one of its triangles,
/// the topology of the unpushed grid kept: the flat triangle is
/// stress-free there and a 10 % pull converges. (b) A node pushed to within
/// 1e-3 of a neighbour: Delaunay makes needles of it; the pull converges
/// too.
#[test]
fn nearly_degenerate_triangles_converge() {
    let spec = TissueSpec {
        nodal: Network::elastic(1.0),
        vertex: Network::elastic(0.1),
        area_penalty: 1.0,
        ..Default::default()
    };
    // (a) node 12 (the centre of a 4×4 grid) onto an edge
    let points = perturbed_grid(4, 0.1, 1);
    let topology = Topology::build(&points, spec.tol_r).unwrap();
    let centre = 12u32;
    let t = topology
        .triangles()
        .iter()
        .position(|t| t.contains(&centre))
        .unwrap();
    let tri = topology.triangles()[t];
    let others: Vec<usize> = tri
        .iter()
        .filter(|&&n| n != centre)
        .map(|&n| n as usize)
        .collect();
    let mid = [
        0.5 * (points[others[0]][0] + points[others[1]][0]),
        0.5 * (points[others[0]][1] + points[others[1]][1]),
    ];
    let mut pushed = points.clone();
    let c = centre as usize;
    let f = 0.999;
    pushed[c] = [
        points[c][0] + f * (mid[0] - points[c][0]),
        points[c][1] + f * (mid[1] - points[c][1]),
    ];
    let tissue = Tissue::with_topology(pushed, topology, spec.clone(), vec![]).unwrap();
    let u0 = tissue.initial_state();
    let q0 = min_quality(&tissue, &u0);
    assert!(q0 < 0.01, "q = {q0}");
    assert_eq!(inverted(&tissue, &u0), 0);
    let mut p = Pulled::from_tissue(tissue);
    let mut u = p.loaded(0.1);
    let report = p
        .system
        .solve(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap_or_else(|e| panic!("pushed onto an edge: {e}"));
    let (q1, r) = (min_quality(&p.tissue, &u), p.reaction(&u));
    eprintln!(
        "node on an edge: q {q0:.2e} → {q1:.2e}, {} iterations ({} shifted), R = {r:.6}, inverted {}",
        report.iterations,
        report.shifted_iterations,
        inverted(&p.tissue, &u)
    );
    assert!(finite(&u));
    assert!(p.free_residual(&u) <= 1e-10);
    assert!(r > 0.0 && r.is_finite());
    // FINDING: the flat triangle folds under the pull (nothing in the
    // energy forbids it); no other does
    assert!(inverted(&p.tissue, &u) <= 1);
    assert!(report.iterations <= 10, "{report:?}");

    // (b) node 12 to within 1e-3 of node 13: needles
    let mut close = points.clone();
    close[12] = [points[13][0] - 1e-3, points[13][1]];
    let mut p = Pulled::new(close, spec);
    let u0 = p.u0.clone();
    let q0 = min_quality(&p.tissue, &u0);
    assert!(q0 < 0.01, "q = {q0}");
    let mut u = p.loaded(0.1);
    // the needle's bar (length 1e-3) is 1e6 times stiffer than the others:
    // at the default absolute 1e-10 the residual stalls at its round-off
    match p.system.solve(&mut u, &NewtonOptions::default(), &mut ()) {
        Ok(r) => eprintln!("needles, default tolerance: {} iterations", r.iterations),
        Err(SolveError::NotConverged { residual, .. }) => {
            eprintln!("needles, default tolerance: NotConverged, ‖g‖ = {residual:.3e}");
            assert!(residual < 1e-8, "{residual:e}");
        }
        Err(e) => panic!("needles, default tolerance: {e}"),
    }
    assert!(finite(&u));
    // measured against the needle's stiffness the residual converges
    let mut u = p.loaded(0.1);
    let options = NewtonOptions {
        tolerances: Tolerances {
            force_scale: ForceScale::Fixed(1e2),
            ..Tolerances::source()
        },
        ..Default::default()
    };
    let report = p
        .system
        .solve(&mut u, &options, &mut ())
        .unwrap_or_else(|e| panic!("needles: {e}"));
    let r = p.reaction(&u);
    eprintln!(
        "needles: q {q0:.2e} → {:.2e}, {} iterations ({} shifted), R = {r:.6}, inverted {}",
        min_quality(&p.tissue, &u),
        report.iterations,
        report.shifted_iterations,
        inverted(&p.tissue, &u)
    );
    assert!(finite(&u));
    assert!(p.free_residual(&u) <= 1e-8);
    assert!(r > 0.0 && r.is_finite());
}

/// Triangles inverted by large deformation. (a) A start with an interior
/// node thrown past its neighbours (its triangles inverted): Newton brings
/// it back to the stress-free state. (b) A 60 % compression in one step:
/// converges (cutting if needed) with every value finite; folded triangles
/// are counted. (c) Every vertex relaxed with a weak ξ-penalty under a 50 %
/// stretch: without the ξ bound vertices leave their triangles (ξ outside
/// the simplex), with it they stay inside; the state stays finite and
/// Newton converges either way.
#[test]
fn inverted_triangles_stay_finite() {
    let spec = TissueSpec {
        nodal: Network::elastic(1.0),
        vertex: Network::elastic(0.1),
        area_penalty: 1.0,
        ..Default::default()
    };
    // (a)
    let mut tissue = Tissue::new(perturbed_grid(4, 0.1, 1), spec.clone()).unwrap();
    let u0 = tissue.initial_state();
    let mut c = tissue.no_constraints();
    tissue.boundary_nodes().iter().for_each(|&i| c.fix_node(i));
    let mut system = System::new(tissue.build_model().unwrap(), c).unwrap();
    let mut u = u0.clone();
    u[2 * 12] += 1.6;
    u[2 * 12 + 1] += 0.3;
    let flipped = inverted(&tissue, &u);
    assert!(flipped >= 2, "{flipped}");
    let e_start = system.energy(&u);
    let report = system
        .solve(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap_or_else(|e| panic!("thrown node: {e}"));
    let back = max_abs_diff(&u, &u0);
    eprintln!(
        "thrown node: {flipped} inverted triangles, E {e_start:.3e} → {:.3e} in {} iterations ({} shifted, {} cut); max |u − u0| = {back:.2e}; inverted after {}",
        report.energy,
        report.iterations,
        report.shifted_iterations,
        report.cut_iterations,
        inverted(&tissue, &u)
    );
    assert!(finite(&u));
    assert_eq!(inverted(&tissue, &u), 0);
    assert!(back < 1e-8, "{back}");

    // (b)
    let mut s = Stretch::s5(1.0, 0.1, 1.0);
    s.grid = 4;
    s.steps = 1;
    s.stretch = -0.6;
    match run_stretch(&s) {
        Ok(run) => {
            let st = &run.steps[0];
            eprintln!(
                "60 % compression in 1 step: {} iterations, {} cuts, R = {:.6}, inverted {} of {}, q_min {:.3e}",
                st.iterations,
                st.cuts,
                st.reaction,
                inverted(&run.tissue, &run.state),
                run.tissue.topology.triangles().len(),
                min_quality(&run.tissue, &run.state)
            );
            assert!(finite(&run.state));
            assert!(st.reaction < 0.0, "{}", st.reaction);
        }
        Err(e) => {
            eprintln!("60 % compression: {e}");
            assert!(matches!(e, SceneError::Solve { .. }), "{e}");
        }
    }

    // (c), without and with the ξ bound (the default)
    for bound in [false, true] {
        let mut s = Stretch::s5(1.0, 0.1, 1.0);
        s.grid = 4;
        s.steps = 1;
        s.stretch = 0.5;
        s.spec.relaxed = Relaxed::All;
        s.spec.xi_penalty = 1e-3;
        s.spec.xi_bound = bound;
        s.newton.max_iterations = 100;
        let run = run_stretch(&s).unwrap_or_else(|e| panic!("ξ relaxed: {e}"));
        let outside = (0..run.tissue.topology.triangles().len())
            .map(|t| {
                let [a, b] = run.tissue.xi(&run.state, t);
                (-a).max(-b).max(a + b - 1.0)
            })
            .fold(f64::NEG_INFINITY, f64::max);
        let st = &run.steps[0];
        eprintln!(
            "ξ relaxed, λ_ξ = 1e-3, 50 %, bound {bound}: {} iterations, {} cuts, R = {:.6}, furthest vertex outside its triangle by {outside:.3e} in ξ",
            st.iterations, st.cuts, st.reaction
        );
        assert!(finite(&run.state));
        assert!(st.reaction > 0.0);
        if bound {
            assert!(outside < -0.99 * monolayer::tissue::XI_MARGIN, "{outside}");
        } else {
            assert!(outside > 0.1, "{outside}");
        }
    }
}

/// A remodelling storm: a 6×6 grid perturbed by 0.4 of the spacing; before
/// each of 8 steps its interior nodes are shuffled by up to 0.3, the
/// shuffled tissue re-triangulated with the full consistent map
/// ([`Remodel::after_step`]: many neighbour changes, targets far from
/// equilibrium), then solved with the boundary clamped and committed. Every
/// solve converges, every map reports finite errors (round-off when it says
/// feasible), and the state stays finite.
#[test]
fn remodelling_storm_stays_finite() {
    let spec = TissueSpec {
        nodal: Network::elastic(1.0),
        vertex: Network::elastic(0.1),
        area_penalty: 0.0,
        ..Default::default()
    };
    let remodel = Remodel {
        policy: RestPolicy::Refresh,
        map: Some((MapNetworks::Full, MapVariant::Consistent)),
        scope: Default::default(),
    };
    let mut tissue = Tissue::new(perturbed_grid(6, 0.4, 3), spec).unwrap();
    let mut model = tissue.build_model().unwrap();
    let mut u = tissue.initial_state();
    let mut mapper = EquilibriumMap::new();
    let mut rng = Rng(7);
    let (mut events, mut infeasible, mut iterations) = (Vec::new(), 0, Vec::new());
    let options = NewtonOptions {
        max_iterations: 100,
        ..Default::default()
    };
    for step in 1..=8 {
        let boundary = tissue.boundary_nodes();
        for i in (0..tissue.nodes.len()).filter(|i| !boundary.contains(i)) {
            u[tissue.dofs.node(i, 0)] += rng.uniform(-0.3, 0.3);
            u[tissue.dofs.node(i, 1)] += rng.uniform(-0.3, 0.3);
        }
        match remodel.after_step(&tissue, &model, &u, step, &mut mapper) {
            Ok(Some(r)) => {
                let map = r.map.clone().unwrap();
                eprintln!(
                    "storm step {step}: events nodal {} vertex {}; map error {:.2e} → {:.2e}, feasible {}, infeasible bars {}",
                    r.nodal_events,
                    r.vertex_events,
                    map.error_before,
                    map.error_after,
                    map.feasible,
                    map.infeasible_bars
                );
                assert!(map.error_after.is_finite() && map.error_before.is_finite());
                if map.feasible {
                    assert!(map.error_after < 1e-6, "{map:?}");
                }
                infeasible += map.infeasible_bars;
                events.push(r.nodal_events + r.vertex_events);
                (tissue, model, u) = (r.tissue, r.model, r.state);
                assert!(finite(&u));
                assert!(model.energies(&u).iter().all(|(_, e)| e.is_finite()));
            }
            Ok(None) => events.push(0),
            Err(e) => panic!("storm step {step}: {e}"),
        }
        let mut c = tissue.no_constraints();
        tissue.boundary_nodes().iter().for_each(|&i| c.fix_node(i));
        let mut system = System::new(model, c).unwrap();
        let report = system
            .solve(&mut u, &options, &mut ())
            .unwrap_or_else(|e| panic!("storm step {step}: {e}"));
        iterations.push(report.iterations);
        assert!(finite(&u), "step {step}");
        system.commit(&u);
        model = system.into_parts().0;
    }
    eprintln!(
        "storm: events per step {events:?}, Newton iterations {iterations:?}, infeasible bars {infeasible}"
    );
    // every step remodels but those whose re-triangulation would split
    // the tissue into pieces, which keep their topology (`remesh`): step 3
    // here (events 81, 113, 0, 70, 125, 123, 84, 122)
    assert!(
        events.iter().filter(|&&e| e >= 4).count() >= 7,
        "{events:?}"
    );
    assert!(events.iter().sum::<usize>() >= 8 * 10, "{events:?}");
}

/// The map on a pulled 3×3 tissue (one interior… four interior nodes) with
/// targets no bar system can give: (a) a compression 100 times the tension
/// the pull gives (a force only a negative rest length could give: beyond
/// the most compressive force `−k/(4l)` of a bar); (b) a net force (the
/// normal equations are singular along the rigid translations and the
/// target has a component there). Both report `feasible = false` with
/// finite errors, keep every rest length positive, and the model still
/// solves.
#[test]
fn infeasible_and_singular_maps_fall_back() {
    let spec = TissueSpec {
        nodal: Network::elastic(1.0),
        vertex: Network::elastic(0.1),
        area_penalty: 0.0,
        ..Default::default()
    };
    let mut p = Pulled::new(perturbed_grid(3, 0.1, 1), spec);
    let mut u = p.loaded(0.1);
    p.system
        .solve(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap();
    let pulled = MapTargets::record(&p.tissue, p.system.model(), &u);
    let n = 2 * p.tissue.nodes.len();
    let compressed = MapTargets {
        nodal: pulled.nodal.iter().map(|x| -100.0 * x).collect(),
        rest: pulled.rest.iter().map(|x| -100.0 * x).collect(),
    };
    let net = MapTargets {
        nodal: (0..n).map(|d| if d % 2 == 0 { 0.5 } else { 0.0 }).collect(),
        rest: vec![0.0; n],
    };
    for (name, targets) in [("compression ×100", &compressed), ("net force", &net)] {
        for variant in [MapVariant::Consistent, MapVariant::Source] {
            let mut model = p.tissue.build_model_at(&u).unwrap();
            let sets = p.tissue.sets.clone();
            let report =
                map_rest_lengths(&sets, &mut model, &u, targets, MapNetworks::Full, variant)
                    .unwrap_or_else(|e| panic!("{name}, {variant:?}: {e}"));
            eprintln!(
                "map {name}, {variant:?}: feasible {}, infeasible bars {} of {}, error {:.3e} → {:.3e}, max rest change {:.3e}",
                report.feasible,
                report.infeasible_bars,
                report.bars,
                report.error_before,
                report.error_after,
                report.max_relative_change
            );
            assert!(!report.feasible, "{name}, {variant:?}: {report:?}");
            assert!(report.error_after.is_finite() && report.max_relative_change.is_finite());
            if name.starts_with("compression") {
                assert!(report.infeasible_bars > 0, "{report:?}");
            }
            // every rest length stays positive and finite: the energy is
            // finite and the mapped model still solves
            let set = &model[sets.nodal[0]];
            assert!(set.elements().iter().all(|b| {
                b.law
                    .committed_rest()
                    .is_some_and(|r| r > 0.0 && r.is_finite())
            }));
            let mut system = System::new(model, p.system.constraints().clone()).unwrap();
            let mut v = u.clone();
            let solved = system.solve(&mut v, &NewtonOptions::default(), &mut ());
            eprintln!("  then solved: {solved:?}");
            assert!(solved.is_ok(), "{solved:?}");
            assert!(finite(&v));
        }
    }
}

/// Ablation with the wound interior ×1e-6 (spec §8b): (a) built so
/// ([`Wound`]; ablated cells lose their area term) and pulled by 10 %;
/// (b) ablated mid-run with `scale_stiffness(1e-6)` on the bars of the
/// converged, pulled tissue, then re-solved: the wound opens, the reaction
/// drops, Newton converges.
#[test]
fn ablation_with_tiny_stiffness_converges() {
    let ablated = vec![12u32];
    let base = TissueSpec {
        nodal: Network::elastic(1.0),
        vertex: Network::elastic(0.1),
        area_penalty: 1.0,
        ..Default::default()
    };
    let wounded = TissueSpec {
        wound: Wound {
            ablated: ablated.clone(),
            stiffness: 1e-6,
            ring_contractility: 1.0,
        },
        ..base.clone()
    };
    let mut intact = Pulled::new(perturbed_grid(4, 0.1, 1), base);
    let mut u_intact = intact.loaded(0.1);
    intact
        .system
        .solve(&mut u_intact, &NewtonOptions::default(), &mut ())
        .unwrap();
    let r_intact = intact.reaction(&u_intact);
    // (a)
    let mut p = Pulled::new(perturbed_grid(4, 0.1, 1), wounded);
    let mut u = p.loaded(0.1);
    let report = p
        .system
        .solve(&mut u, &NewtonOptions::default(), &mut ())
        .unwrap_or_else(|e| panic!("wound ×1e-6: {e}"));
    let r = p.reaction(&u);
    eprintln!(
        "wound ×1e-6 built in: {} iterations ({} shifted), R = {r:.6} (intact {r_intact:.6})",
        report.iterations, report.shifted_iterations
    );
    assert!(finite(&u) && p.free_residual(&u) <= 1e-10);
    assert!(r > 0.0 && r < r_intact, "{r} vs {r_intact}");
    // (b) mid-run on the intact, converged tissue
    let tissue = &intact.tissue;
    intact.system.commit(&u_intact);
    let edges = tissue.topology.edges();
    if let Some(bars) = intact.system.elements_mut(tissue.sets.nodal[0]) {
        for (bar, e) in bars.iter_mut().zip(edges) {
            if tissue.nodal_part(e.nodes) != WoundPart::Intact || e.nodes.contains(&12) {
                bar.law.scale_stiffness(1e-6);
            }
        }
    }
    let before = intact.system.energy(&u_intact);
    let report = intact
        .system
        .solve(&mut u_intact, &NewtonOptions::default(), &mut ())
        .unwrap_or_else(|e| panic!("ablated mid-run: {e}"));
    let r_after = intact.reaction(&u_intact);
    eprintln!(
        "ablated mid-run (nodal bars of cell 12 ×1e-6): E {before:.4e} → {:.4e} in {} iterations ({} shifted), R {r_intact:.6} → {r_after:.6}",
        report.energy, report.iterations, report.shifted_iterations
    );
    assert!(finite(&u_intact) && intact.free_residual(&u_intact) <= 1e-10);
    assert!(report.energy <= before);
    assert!(
        r_after > 0.0 && r_after < r_intact,
        "{r_after} vs {r_intact}"
    );
}

/// A cell given a zero (or negative) reference area through
/// `Tissue::with_topology` is a typed error naming the cell when the model
/// is built; a NaN reference area means "not a cell yet" and takes the
/// current area.
#[test]
fn zero_reference_area_is_a_typed_error() {
    let spec = TissueSpec {
        area_penalty: 1.0,
        ..Default::default()
    };
    let points = perturbed_grid(3, 0.1, 1);
    let reference = Tissue::new(points.clone(), spec.clone()).unwrap();
    let cell = reference.topology.cells()[0].node as usize;
    for bad in [0.0, -0.5] {
        let mut area0 = reference.area0.clone();
        area0[cell] = bad;
        let topology = Topology::build(&points, spec.tol_r).unwrap();
        let mut tissue =
            Tissue::with_topology(points.clone(), topology, spec.clone(), area0).unwrap();
        let e = tissue
            .build_model()
            .err()
            .expect("a zero reference area must fail")
            .to_string();
        eprintln!("area0 = {bad}: {e}");
        assert!(e.contains(&format!("cell {cell} has area {bad}")), "{e}");
    }
    let mut area0 = reference.area0.clone();
    area0[cell] = f64::NAN;
    let topology = Topology::build(&points, spec.tol_r).unwrap();
    let mut tissue = Tissue::with_topology(points, topology, spec, area0).unwrap();
    let model = tissue.build_model().unwrap();
    let u = tissue.initial_state();
    assert!(
        model
            .energies(&u)
            .iter()
            .all(|(_, e)| abs_diff_eq!(*e, 0.0, epsilon = 1e-20))
    );
}

/// The power law below its homeostatic strain with a fractional exponent
/// (`ε = 0.01 < ε_c = 0.05`, `n = 2.5`): (a) a held bar's strain rises
/// monotonically towards `ε_c` and never overshoots; (b) a clamped tissue
/// of such nodal bars (elastic vertex bars) held for 20 steps: Newton
/// converges every step and the nodal strains approach `ε_c` from below.
#[test]
fn power_law_below_homeostatic_strain_with_fractional_n() {
    let (gamma, eps_c, n) = (20.0, 0.05, 2.5);
    let law = PowerLaw::new(1.0, gamma, eps_c, n, 0.5, 0.1, 1.0).unwrap();
    let samples = hold_bar(AnyLaw::PowerLaw(law), 1.01, 0.1, 200, 0.0);
    let strains: Vec<f64> = samples.iter().map(|s| s.strain).collect();
    let last = *strains.last().unwrap();
    eprintln!(
        "power law n = 2.5, held at ε0 = 0.01: ε after 1, 10, 200 steps = {:.5}, {:.5}, {last:.5} (ε_c = {eps_c})",
        strains[0], strains[9]
    );
    assert!(strains.iter().all(|e| e.is_finite()));
    assert!(strains.windows(2).all(|w| w[1] >= w[0]), "monotone");
    assert!(strains.iter().all(|&e| e < eps_c + 1e-12), "no overshoot");
    // exactly dε/dt = γ (ε_c − ε)^n for a held bar: the gap closes as
    // (gap₀^(1−n) + (n−1) γ t)^(1/(1−n))
    let gap = |t: f64| (0.04f64.powf(1.0 - n) + (n - 1.0) * gamma * t).powf(1.0 / (1.0 - n));
    let exact = eps_c - gap(20.0);
    eprintln!("  closed form at t = 20: ε = {exact:.5}");
    assert!(strains[0] > 0.01);
    assert!((eps_c - last) / gap(20.0) - 1.0 < 0.02, "{last} vs {exact}");
    assert!(
        (eps_c - last) / gap(20.0) - 1.0 > -0.02,
        "{last} vs {exact}"
    );
    // n < 2: the tangent is singular at ε_c, the update stays finite
    let law = PowerLaw::new(1.0, gamma, eps_c, 1.5, 0.5, 0.1, 1.0).unwrap();
    let s15 = hold_bar(AnyLaw::PowerLaw(law), 1.01, 0.1, 200, 0.0);
    let last15 = s15.last().unwrap().strain;
    eprintln!("power law n = 1.5: ε after 200 steps = {last15:.6}");
    assert!(
        s15.iter()
            .all(|s| s.strain.is_finite() && s.strain < eps_c + 1e-9)
    );
    assert_abs_diff_eq!(last15, eps_c, epsilon = 1e-3);

    // (b) a clamped tissue
    let mut s = Stretch::held_active(gamma, eps_c, 20);
    s.grid = 4;
    s.stretch = 0.01;
    s.spec.nodal = Network::of(1.0, Material::PowerLaw { gamma, eps_c, n });
    s.spec.vertex = Network::elastic(0.1);
    s.spec.dt = 0.1;
    let mut strains = Vec::new();
    let run = run_stretch_with(&s, &mut |tissue, system, u, step| {
        let frame = tissue.frame(system.model(), u, step.time);
        let e = &frame
            .nodal_bar_fields
            .iter()
            .find(|f| f.name == "strain")
            .unwrap()
            .values;
        let (lo, hi) = e
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        strains.push((lo, hi));
    })
    .unwrap_or_else(|e| panic!("power-law tissue: {e}"));
    let its: Vec<usize> = run.steps.iter().map(|s| s.iterations).collect();
    let (lo, hi) = *strains.last().unwrap();
    eprintln!(
        "power-law tissue held 20 steps: iterations {its:?}; nodal strain range {:.4}…{:.4} → {lo:.4}…{hi:.4}; R {:.4e} → {:.4e}",
        strains[0].0,
        strains[0].1,
        run.steps[0].reaction,
        run.steps.last().unwrap().reaction
    );
    assert!(finite(&run.state));
    assert!(its.iter().all(|&i| i <= 15), "{its:?}");
    assert!(hi < eps_c + 1e-6, "overshoot {hi}");
    assert!(lo > strains[0].0, "strains rise: {lo} vs {}", strains[0].0);
}

/// The active law with `γΔt = 1e3` (stiff rheology). Backward Euler
/// (θ = 1) is L-stable: a held bar reaches its homeostatic strain in one
/// step and a stretched, clamped tissue of active bars (`ε_c = 0`) loses
/// its stress in one step, Newton converging every step. With θ = 0.5 the
/// scheme is not L-stable: measured below (finite either way).
#[test]
fn active_law_with_large_gamma_dt() {
    let (gamma, eps_c) = (1e3, 0.05);
    let law = Active::new(1.0, gamma, eps_c, 1.0, 1.0, 1.0).unwrap();
    let held = hold_bar(AnyLaw::Active(law), 1.2, 1.0, 3, 0.0);
    eprintln!(
        "active γΔt = 1e3, θ = 1, held at ε0 = 0.2: ε = {:?}",
        held.iter().map(|s| s.strain).collect::<Vec<_>>()
    );
    assert!(
        held.iter()
            .all(|s| abs_diff_eq!(s.strain, eps_c, epsilon = 2e-4)),
        "{held:?}"
    );
    let law = Active::new(1.0, gamma, eps_c, 0.5, 1.0, 1.0).unwrap();
    let held = hold_bar(AnyLaw::Active(law), 1.2, 1.0, 4, 0.0);
    eprintln!(
        "active γΔt = 1e3, θ = 0.5: ε = {:?}",
        held.iter().map(|s| s.strain).collect::<Vec<_>>()
    );
    // FINDING: the trapezoidal rule amplifies the strain error by
    // (1 − ½γΔt(1+ε_c)) / (1 + ½γΔt(1+ε_c)) ≈ −0.996: finite, but it
    // oscillates about ε_c instead of settling (use θ = 1 for γΔt ≫ 1)
    assert!(held.iter().all(|s| s.strain.is_finite() && s.rest > 0.0));
    assert!(
        held.iter().all(|s| (s.strain - eps_c).abs() > 0.04),
        "{held:?}"
    );
    assert!(
        held.windows(2)
            .all(|w| (w[0].strain - eps_c) * (w[1].strain - eps_c) < 0.0),
        "alternates: {held:?}"
    );

    // a clamped tissue, 10 % in one step, held 3 steps
    let mut s = Stretch::held_active(gamma, 0.0, 3);
    s.grid = 4;
    s.spec.theta = 1.0;
    let run = run_stretch(&s).unwrap_or_else(|e| panic!("active tissue θ = 1: {e}"));
    let mut elastic = Stretch::held_active(0.0, 0.0, 0);
    elastic.grid = 4;
    let r_elastic = run_stretch(&elastic).unwrap().steps[0].reaction;
    let r: Vec<f64> = run.steps.iter().map(|s| s.reaction).collect();
    eprintln!(
        "active tissue γΔt = 1e3, θ = 1: R {r:?} (elastic {r_elastic:.4}), iterations {:?}",
        run.steps.iter().map(|s| s.iterations).collect::<Vec<_>>()
    );
    assert!(finite(&run.state));
    assert!(
        r.iter()
            .all(|x| abs_diff_eq!(*x, 0.0, epsilon = 2e-3 * r_elastic)),
        "{r:?}"
    );
    let mut half = s.clone();
    half.spec.theta = 0.5;
    match run_stretch(&half) {
        Ok(run) => {
            let r: Vec<f64> = run.steps.iter().map(|s| s.reaction).collect();
            eprintln!(
                "active tissue γΔt = 1e3, θ = 0.5: R {r:?}, cuts {:?}",
                run.steps.iter().map(|s| s.cuts).collect::<Vec<_>>()
            );
            assert!(finite(&run.state));
            assert!(
                r.iter()
                    .all(|x| abs_diff_eq!(*x, 0.0, epsilon = 1e-3 * r_elastic)),
                "{r:?}"
            );
        }
        Err(e) => {
            eprintln!("active tissue γΔt = 1e3, θ = 0.5: {e}");
            assert!(matches!(e, SceneError::Solve { .. }), "{e}");
        }
    }
}

/// Automatic load-step cutting: S5 with λ_A = 5 and Newton limited to 8
/// iterations fails a 100 % stretch in a single step without cutting; with
/// cutting it converges, reports the cuts, and matches the 10-step answer
/// (which plain Newton reaches: 5–6 iterations a step). Without the limit,
/// plain Newton does converge in one step — to another equilibrium
/// (FINDING: R differs by 0.5 %): an elastic tissue with areas is not
/// path-independent at 100 %.
#[test]
fn load_step_cutting_recovers_a_large_step() {
    let mut s = Stretch::s5(1.0, 0.1, 5.0);
    s.stretch = 1.0;
    s.steps = 10;
    let ten = run_stretch(&s).unwrap_or_else(|e| panic!("10 steps: {e}"));
    assert!(ten.steps.iter().all(|s| s.cuts == 0));
    let r10 = ten.steps.last().unwrap().reaction;
    s.steps = 1;
    s.newton.max_iterations = 8;
    s.max_cuts = 0;
    let plain = run_stretch(&s).err().expect("plain Newton must fail");
    eprintln!("100 % in 1 step, 8 iterations, no cuts: {plain}");
    assert!(
        matches!(
            plain,
            SceneError::Solve {
                step: 1,
                source: SolveError::NotConverged { .. }
            }
        ),
        "{plain}"
    );
    s.max_cuts = 6;
    let cut = run_stretch(&s).unwrap_or_else(|e| panic!("with cuts: {e}"));
    let st = &cut.steps[0];
    let du = max_abs_diff(&cut.state, &ten.state);
    eprintln!(
        "100 % in 1 step with cuts: {} cuts, {} iterations, R = {} (10 steps: {r10}), max |Δu| = {du:.2e}",
        st.cuts, st.iterations, st.reaction
    );
    assert!(st.cuts > 0);
    assert_relative_eq!(st.reaction, r10, max_relative = 1e-8);
    assert!(du < 1e-8, "{du}");
    // cuts run out: the error as without cutting
    s.max_cuts = 1;
    s.newton.max_iterations = 3;
    let e = run_stretch(&s)
        .err()
        .expect("1 cut, 3 iterations must fail");
    eprintln!("1 cut, 3 iterations: {e}");
    assert!(matches!(e, SceneError::Solve { step: 1, .. }), "{e}");
    // unlimited plain Newton: another equilibrium
    s.max_cuts = 0;
    s.newton.max_iterations = 50;
    let one = run_stretch(&s).unwrap();
    eprintln!(
        "100 % in 1 step, plain Newton, 50 iterations: {} iterations, R = {} vs {r10}",
        one.steps[0].iterations, one.steps[0].reaction
    );
}

/// Cutting a rheological step halves Δt with the displacement: a held
/// active tissue whose single load step is cut (Newton limited to 3
/// iterations) gives the answer of the same tissue loaded in as many equal
/// sub-steps with Δt divided alike, when the cuts are uniform; the steps
/// after it run with the full Δt again.
#[test]
fn load_step_cutting_keeps_the_theta_scheme() {
    let mut s = Stretch::held_active(0.5, 0.0, 2);
    s.grid = 4;
    s.stretch = 0.3;
    s.newton.max_iterations = 3;
    // from the grips moved alone (from the load-step predictor's start, 3
    // iterations are enough and nothing is cut)
    s.predictor = false;
    let cut = run_stretch(&s).unwrap_or_else(|e| panic!("cut: {e}"));
    let cuts: Vec<u32> = cut.steps.iter().map(|s| s.cuts).collect();
    eprintln!("active, 30 % in 1 step, 3 iterations: cuts {cuts:?}");
    assert!(cuts[0] > 0 && cuts[1..].iter().all(|&c| c == 0), "{cuts:?}");
    // uniform cuts: 2^d sub-steps, 2^d − 1 cuts
    let subs = (cuts[0] + 1) as usize;
    assert!(subs.is_power_of_two(), "non-uniform cuts {cuts:?}");
    let mut fine = s.clone();
    fine.newton.max_iterations = 50;
    fine.max_cuts = 0;
    fine.steps = subs;
    fine.hold_steps = 0;
    fine.spec.dt = s.spec.dt / subs as f64;
    let fine = run_stretch(&fine).unwrap();
    let (a, b) = (cut.steps[0].reaction, fine.steps.last().unwrap().reaction);
    eprintln!("  after the load step: R = {a} (cut) vs {b} ({subs} steps of Δt/{subs})");
    assert_relative_eq!(a, b, max_relative = 1e-8);
    // the hold steps relax with the full Δt: the reaction keeps falling
    let r: Vec<f64> = cut.steps.iter().map(|s| s.reaction).collect();
    assert!(r.windows(2).all(|w| w[1] < w[0]), "{r:?}");
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 30,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(8),
        ..ProptestConfig::default()
    })]

    /// Random perturbed tissues and random loads: the solver converges or
    /// returns a typed error; every accepted line-search step decreases the
    /// energy (up to 1e-12 of it: the round-off allowance of the line
    /// search); "converged" means the final free-DOF residual meets the
    /// tolerance; the state is always finite.
    #[test]
    fn random_tissues_and_loads(
        n in 2usize..=6,
        amplitude in 0.0f64..0.3,
        log_kd in -3.0f64..3.0,
        log_kv in -3.0f64..3.0,
        log_la in prop::option::of(-3.0f64..3.0),
        stretch in -0.3f64..0.5,
        seed in 0u64..1000,
    ) {
        let (kd, kv) = (10f64.powf(log_kd), 10f64.powf(log_kv));
        let la = log_la.map_or(0.0, |x| 10f64.powf(x));
        let spec = TissueSpec {
            nodal: Network::elastic(kd),
            vertex: Network::elastic(kv),
            area_penalty: la,
            ..Default::default()
        };
        let mut p = Pulled::new(perturbed_grid(n, amplitude, seed), spec);
        let mut u = p.loaded(stretch);
        let scale = kd.max(kv).max(la);
        let options = NewtonOptions {
            tolerances: Tolerances {
                force_scale: ForceScale::Fixed(scale),
                ..Tolerances::source()
            },
            max_iterations: 100,
            ..Default::default()
        };
        let mut log: Vec<Iteration> = Vec::new();
        let result = p.system.solve(&mut u, &options, &mut log);
        prop_assert!(finite(&u), "non-finite state");
        for w in log.windows(2) {
            let slack = 1e-12 * w[0].energy.abs();
            prop_assert!(
                w[1].energy <= w[0].energy + slack,
                "energy rose {} → {} at iteration {}",
                w[0].energy,
                w[1].energy,
                w[1].iteration
            );
        }
        match result {
            Ok(report) => {
                let g = p.free_residual(&u);
                // at the round-off floor the residual may lie above the
                // (absolute) tolerance, never above the floor's bound
                let tol = match report.stop {
                    Stop::RoundOffFloor => 1e-6 * scale,
                    _ => 1e-10 * scale,
                };
                prop_assert!(g <= tol, "converged ({:?}) but ‖g‖ = {g:e} > {tol:e}", report.stop);
                prop_assert!(report.residual_norm <= tol);
                prop_assert!(report.energy.is_finite() && report.energy >= 0.0);
            }
            Err(e) => {
                prop_assert!(
                    matches!(
                        e,
                        SolveError::NotConverged { .. } | SolveError::LineSearchFailed { .. }
                    ),
                    "unexpected error {e}"
                );
            }
        }
    }
}

/// Bad scene and wound parameters from code and from scene files are typed
/// errors naming the parameter (checked before anything is built or
/// allocated): a non-finite amplitude (the grid sampler would panic on it),
/// a grid too large to allocate, a stretch ≤ −1, NaN Newton tolerances, an
/// ablated node that does not exist, a NaN wound stiffness, a topology of
/// other nodes, and out-of-range `loading.max_cuts` / `geometry.grid` keys.
#[test]
fn bad_scene_parameters_are_errors() {
    let small = || {
        let mut s = Stretch::s5(1.0, 0.1, 0.0);
        s.grid = 3;
        s.steps = 1;
        s
    };
    type Edit = fn(&mut Stretch);
    let cases: Vec<(&str, Edit)> = vec![
        ("amplitude", |s| s.amplitude = f64::INFINITY),
        ("amplitude", |s| s.amplitude = f64::NAN),
        ("grid", |s| s.grid = usize::MAX),
        ("grid", |s| s.grid = 0),
        ("stretch", |s| s.stretch = -1.0),
        ("stretch", |s| s.stretch = f64::NAN),
        ("newton.residual_tol", |s| {
            s.newton.tolerances.residual = Some(f64::NAN)
        }),
        ("newton.min_step", |s| {
            s.newton.line_search = Some(Armijo {
                min_step: 0.0,
                ..Default::default()
            })
        }),
        ("wound.ablated", |s| s.spec.wound.ablated = vec![16]),
        ("wound.stiffness", |s| {
            s.spec.wound.ablated = vec![5];
            s.spec.wound.stiffness = f64::NAN
        }),
    ];
    for (name, edit) in cases {
        let mut s = small();
        edit(&mut s);
        let e = run_stretch(&s).err().expect("must fail").to_string();
        eprintln!("{name}: {e}");
        assert!(e.contains(name), "{name} not named in: {e}");
    }
    // the sampler itself no longer panics on a non-finite amplitude
    assert!(
        perturbed_grid(2, f64::INFINITY, 1)
            .iter()
            .all(|p| p[0].is_nan())
    );
    // a topology of other nodes
    let points = perturbed_grid(3, 0.1, 1);
    let topology = Topology::build(&perturbed_grid(2, 0.1, 1), 0.54).unwrap();
    let e = Tissue::with_topology(points, topology, TissueSpec::default(), vec![])
        .err()
        .expect("mismatch")
        .to_string();
    assert!(e.contains("topology has 9 nodes, the tissue 16"), "{e}");
    // scene files
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/s5.toml"),
    )
    .unwrap();
    let with = |arg: &str| {
        let set = monolayer::scene_file::Override::parse(arg).unwrap();
        monolayer::scene_file::parse_with(&text, "s5.toml", &[set])
    };
    let e = with("loading.max_cuts=31").unwrap_err();
    assert_eq!(e.key(), Some("loading.max_cuts"), "{e}");
    let Ok(monolayer::scenes::Scene::Stretch(ok)) = with("loading.max_cuts=0") else {
        panic!("max_cuts = 0 is a scene")
    };
    assert_eq!(ok.max_cuts, 0);
    let e = with("newton.keep_factorization=0.0").unwrap_err();
    assert_eq!(e.key(), Some("newton.keep_factorization"), "{e}");
    let e = with("geometry.grid=100000").unwrap_err();
    assert_eq!(e.key(), Some("geometry.grid"), "{e}");
}

/// Newton options out of range are refused by `newton` itself (for callers
/// that bypass the scenes' validation), naming the option; nothing moves.
#[test]
fn invalid_newton_options_are_errors() {
    let mut p = Pulled::new(perturbed_grid(3, 0.1, 1), TissueSpec::default());
    let u0 = p.loaded(0.1);
    for (name, options) in [
        (
            "newton.min_step",
            NewtonOptions {
                line_search: Some(Armijo {
                    min_step: 0.0,
                    ..Default::default()
                }),
                ..Default::default()
            },
        ),
        (
            "newton.residual_tol",
            NewtonOptions {
                tolerances: Tolerances {
                    residual: Some(f64::NAN),
                    ..Default::default()
                },
                ..Default::default()
            },
        ),
        (
            "newton.max_iterations",
            NewtonOptions {
                max_iterations: 0,
                ..Default::default()
            },
        ),
        (
            "newton.keep_factorization",
            NewtonOptions {
                keep_factorization: Some(1.0),
                ..Default::default()
            },
        ),
    ] {
        let mut u = u0.clone();
        let e = p.system.solve(&mut u, &options, &mut ()).unwrap_err();
        assert!(matches!(e, SolveError::InvalidOption { .. }), "{e}");
        assert!(e.to_string().contains(name), "{e}");
        assert_eq!(u, u0);
    }
}

/// A bar network naming a node it does not have, a support on a third
/// component, and a state of the wrong length are typed errors, not panics.
#[test]
fn bad_indices_from_code_are_errors() {
    let mut t = BarNetwork::pratt_truss(2, 1.0, 1.0);
    t.bar(0, 99, 1.0);
    let e = t.system().err().expect("a bar to node 99").to_string();
    assert!(e.contains("node 99") && e.contains("a bar"), "{e}");
    let mut t = BarNetwork::pratt_truss(2, 1.0, 1.0);
    t.hold(1, 2);
    let e = t.system().err().expect("component 2").to_string();
    assert!(e.contains("component 2"), "{e}");
    let mut system = BarNetwork::pratt_truss(2, 1.0, 1.0).system().unwrap();
    let mut short = vec![0.0; 3];
    let e = system
        .solve(&mut short, &NewtonOptions::default(), &mut ())
        .unwrap_err();
    assert!(matches!(e, SolveError::StateLength { given: 3, .. }), "{e}");
}
