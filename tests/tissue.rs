//! The hybrid tissue on a fixed topology: element and DOF counts follow the
//! effects asked for; the pure cell-centred and pure vertex limits emerge;
//! the stretch scenes S5 and S6 show the source's claims.

use approx::assert_abs_diff_eq;
use monolayer::scenes::stretch::{Stretch, StretchRun, run_stretch};
use monolayer::solver::NewtonOptions;
use monolayer::system::System;
use monolayer::tissue::points::perturbed_grid;
use monolayer::tissue::{Network, Relaxed, Tissue, TissueSpec, sets};

fn counts(spec: TissueSpec) -> (Vec<(String, usize)>, usize) {
    let mut tissue = Tissue::new(perturbed_grid(10, 0.1, 1), spec).unwrap();
    let model = tissue.build_model().unwrap();
    let c = model
        .groups()
        .iter()
        .map(|g| (g.name().to_string(), g.len()))
        .collect();
    (c, tissue.dofs.len())
}

#[test]
fn only_the_effects_asked_for_are_built() {
    // 10×10 grid: 320 edges, 280 interior edges, 81 cells, 121 nodes
    let full = TissueSpec {
        nodal: Network::elastic(1.0),
        vertex: Network::elastic(0.5),
        area_penalty: 2.0,
        ..Default::default()
    };
    let (c, ndofs) = counts(full.clone());
    let expect = |v: &[(&str, usize)]| {
        v.iter()
            .map(|(n, k)| (n.to_string(), *k))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        c,
        expect(&[(sets::NODAL, 320), (sets::VERTEX, 280), (sets::AREA, 81)])
    );
    assert_eq!(ndofs, 242);
    let (c, _) = counts(TissueSpec {
        vertex: Network::elastic(0.0),
        area_penalty: 0.0,
        ..full.clone()
    });
    assert_eq!(c, expect(&[(sets::NODAL, 320)]));
    let (c, _) = counts(TissueSpec {
        nodal: Network::elastic(0.0),
        ..full.clone()
    });
    assert_eq!(c, expect(&[(sets::VERTEX, 280), (sets::AREA, 81)]));
    // relaxing the tissue boundary adds 2 DOFs and one ξ-penalty per boundary triangle
    let mut tissue = Tissue::new(
        perturbed_grid(10, 0.1, 1),
        TissueSpec {
            relaxed: Relaxed::TissueBoundary,
            ..full.clone()
        },
    )
    .unwrap();
    let nb = tissue.topology.boundary_triangles().len();
    assert!((36..=40).contains(&nb), "{nb}");
    assert_eq!(tissue.dofs.len(), 242 + 2 * nb);
    let model = tissue.build_model().unwrap();
    assert_eq!(tissue.sets.xi.map(|h| model[h].len()), Some(nb));
    // every vertex relaxed: 200 triangles
    let (_, ndofs) = counts(TissueSpec {
        relaxed: Relaxed::All,
        ..full
    });
    assert_eq!(ndofs, 242 + 400);
}

#[test]
fn bad_tissue_parameters_are_errors_naming_the_parameter() {
    for (spec, name) in [
        (
            TissueSpec {
                nodal: Network::elastic(-1.0),
                ..Default::default()
            },
            "nodal network, branch 1",
        ),
        (
            TissueSpec {
                vertex: Network::elastic(f64::NAN),
                ..Default::default()
            },
            "vertex network, branch 1",
        ),
        (
            TissueSpec {
                area_penalty: f64::INFINITY,
                ..Default::default()
            },
            "area_penalty",
        ),
        (
            TissueSpec {
                xi_penalty: -1e-3,
                ..Default::default()
            },
            "xi_penalty",
        ),
    ] {
        let e = Tissue::new(perturbed_grid(3, 0.1, 1), spec)
            .err()
            .expect("must fail")
            .to_string();
        assert!(e.contains(name), "{e}");
    }
    let e = Tissue::new(
        perturbed_grid(3, 0.1, 1),
        TissueSpec {
            relaxed: Relaxed::Triangles(vec![999]),
            ..Default::default()
        },
    );
    assert!(e.err().unwrap().to_string().contains("999"));
}

#[test]
fn cell_areas_of_the_elements_match_the_measure() {
    let mut tissue = Tissue::new(
        perturbed_grid(6, 0.15, 3),
        TissueSpec {
            area_penalty: 1.0,
            relaxed: Relaxed::All,
            ..Default::default()
        },
    )
    .unwrap();
    let mut u = tissue.initial_state();
    // move ξ off the barycentre: the measure and the elements must agree
    for (k, x) in u[tissue.dofs.dim() * tissue.nodes.len()..]
        .iter_mut()
        .enumerate()
    {
        *x += 0.05 * ((k as f64) * 1.7).sin();
    }
    let model = tissue.build_model().unwrap();
    let set = &model[tissue.sets.area.unwrap()];
    let measured = tissue.cell_areas(&u);
    let mut local = [0.0; monolayer::elements::MAX_DOFS];
    for (k, cell) in set.elements().iter().enumerate() {
        let local = set.gather(k, &u, &mut local);
        assert_abs_diff_eq!(cell.area(local), measured[k], epsilon = 1e-13);
    }
}

#[test]
fn pure_cell_centred_limit_has_zero_nodal_imbalance() {
    let mut s = Stretch::s5(1.0, 0.0, 0.0);
    s.steps = 3;
    let run = run_stretch(&s).unwrap();
    let last = run.steps.last().unwrap();
    assert!(last.e_nodal < 1e-10, "E_D = {}", last.e_nodal);
    assert_eq!(last.energies.vertex, 0.0);
}

/// `k_D = 0`, every vertex relaxed, line tension (prestrained vertex bars)
/// held by area elasticity: the nodes carry no stiffness of their own and
/// are held as the frame of the vertices (`gauge_nodes`), so the unknowns
/// are exactly the vertex positions — a vertex model. At equilibrium every
/// vertex's forces (bars and areas) balance up to the ξ-penalty, so `E_V`
/// falls in proportion to `λ_ξ`.
#[test]
fn pure_vertex_limit_emerges_with_every_vertex_relaxed() {
    let mut previous = f64::INFINITY;
    for lambda_xi in [1e-3, 1e-5, 1e-7] {
        let spec = TissueSpec {
            nodal: Network::elastic(0.0),
            vertex: Network::elastic(1.0),
            area_penalty: 1.0,
            relaxed: Relaxed::All,
            xi_penalty: lambda_xi,
            vertex_prestrain: 0.1,
            // the limit needs vertices free to slide past their triangles'
            // edges (the nodes are only a fixed gauge here): no ξ bound
            xi_bound: false,
            ..Default::default()
        };
        let mut tissue = Tissue::new(perturbed_grid(10, 0.1, 1), spec).unwrap();
        let gauge = tissue.gauge_nodes();
        assert_eq!(gauge.len(), 121, "every node only frames relaxed vertices");
        let mut constraints = tissue.no_constraints();
        gauge.iter().for_each(|&i| constraints.fix_node(i));
        let mut system = System::new(tissue.build_model().unwrap(), constraints).unwrap();
        let mut u = tissue.initial_state();
        let report = system
            .solve(
                &mut u,
                &NewtonOptions {
                    max_iterations: 100,
                    ..Default::default()
                },
                &mut (),
            )
            .unwrap();
        let e_v = tissue.e_vertex_with_areas(system.model(), &u, |_| true);
        // bars alone do not balance: the cells' pressure takes part
        assert!(tissue.e_vertex(system.model(), &u) > 0.05);
        assert!(
            e_v < 2e-2 * lambda_xi / 1e-3,
            "λ_ξ = {lambda_xi}: E_V = {e_v}"
        );
        assert!(
            e_v < previous / 50.0,
            "E_V must fall with λ_ξ: {e_v} after {previous}"
        );
        previous = e_v;
        assert!(report.iterations <= 60, "{report:?}");
    }
    assert!(previous < 1e-6, "E_V = {previous} at λ_ξ = 1e-7");
}

/// S5 on a fixed topology with `λ_A = 5 max(k_D, k_V)`. The source reports
/// area changes below 5 %; here the mean change stays below 5 % while a few
/// cells at the free edges and grips reach 7–9 % (measured: mean 3.0 % and
/// 1.8 %, worst 6.8 % and 8.4 %), so the worst is bounded at 10 %.
#[test]
fn s5_areas_hold_reaction_is_smooth_and_newton_is_fast() {
    for (kd, kv) in [(1.0, 0.1), (0.1, 1.0)] {
        let run = run_stretch(&Stretch::s5(kd, kv, 5.0 * f64::max(kd, kv))).unwrap();
        let steps = &run.steps;
        assert_eq!(steps.len(), 60);
        let last = steps.last().unwrap();
        assert!(
            last.mean_area_change < 0.05,
            "k_D={kd} k_V={kv}: mean area change {}",
            last.mean_area_change
        );
        let worst_area = steps.iter().map(|s| s.max_area_change).fold(0.0, f64::max);
        assert!(
            worst_area < 0.10,
            "k_D={kd} k_V={kv}: area change {worst_area}"
        );
        let most_iterations = steps.iter().map(|s| s.iterations).max().unwrap();
        assert!(
            most_iterations <= 6,
            "k_D={kd} k_V={kv}: {most_iterations} Newton iterations"
        );
        // monotone and smooth: increments positive, their relative change small
        let r: Vec<f64> = steps.iter().map(|s| s.reaction).collect();
        assert!(r.windows(2).all(|w| w[1] > w[0]), "not monotone: {r:?}");
        let d: Vec<f64> = r.windows(2).map(|w| w[1] - w[0]).collect();
        let jump = d
            .windows(2)
            .map(|w| (w[1] - w[0]).abs() / w[0].abs())
            .fold(0.0, f64::max);
        assert!(jump < 0.1, "k_D={kd} k_V={kv}: increment jumps by {jump}");
    }
}

/// Two runs of one scene reach the same equilibria: reactions equal to
/// 1e-9 at every step.
fn same_reactions(a: &StretchRun, b: &StretchRun) {
    assert_eq!(a.steps.len(), b.steps.len());
    for (a, b) in a.steps.iter().zip(&b.steps) {
        assert!(
            (a.reaction - b.reaction).abs() <= 1e-9 * b.reaction.abs(),
            "step {}: {} vs {}",
            a.step,
            a.reaction,
            b.reaction
        );
    }
}

/// The load-step predictor (`loading.predictor`, on by default) starts each
/// step's Newton from the equilibria extrapolated along the grips'
/// progress — the secant through the last two, then the quadratic through
/// the last three — instead of the last one with only the grip moved: S5
/// reaches the same equilibria (reactions equal to 1e-9 at every step) in
/// far fewer iterations (measured: 120 against 204).
#[test]
fn the_load_step_predictor_saves_iterations_and_changes_no_equilibrium() {
    let with = run_stretch(&Stretch::s5(1.0, 0.1, 5.0)).unwrap();
    let without = run_stretch(&Stretch {
        predictor: false,
        ..Stretch::s5(1.0, 0.1, 5.0)
    })
    .unwrap();
    let total = |run: &StretchRun| run.steps.iter().map(|s| s.iterations).sum::<usize>();
    let (on, off) = (total(&with), total(&without));
    assert!(
        10 * on < 7 * off,
        "{on} iterations with the predictor, {off} without"
    );
    same_reactions(&with, &without);
}

/// The first step has no previous equilibrium to extrapolate from: it
/// starts from the linearised response to the grips' increment
/// (`System::predict_linear`, one factorisation at the rest state). With
/// few, large steps — S5 on a 30 × 30 grid in 3 steps of 10 % — the grips
/// moved alone leave a boundary layer whose tangent is indefinite
/// (measured: 15 iterations on 30 factorisations in the first step, 42 in
/// all); from the linearised response 4 on 5 (13 in all), the same
/// equilibria.
#[test]
fn the_first_step_starts_from_the_linearised_response() {
    let scene = Stretch {
        grid: 30,
        steps: 3,
        ..Stretch::s5(1.0, 0.1, 5.0)
    };
    let with = run_stretch(&scene).unwrap();
    let without = run_stretch(&Stretch {
        predictor: false,
        ..scene.clone()
    })
    .unwrap();
    let (first, first_off) = (&with.steps[0], &without.steps[0]);
    let counts = |run: &StretchRun| {
        run.steps
            .iter()
            .map(|s| (s.iterations, s.factorizations))
            .collect::<Vec<_>>()
    };
    eprintln!(
        "iterations, factorisations per step: {:?} with the predictor, {:?} without",
        counts(&with),
        counts(&without)
    );
    assert!(
        first.iterations <= 6 && 2 * first.iterations < first_off.iterations,
        "first step: {} iterations with the predictor, {} without",
        first.iterations,
        first_off.iterations
    );
    assert!(
        first.factorizations <= 7 && 3 * first.factorizations < first_off.factorizations,
        "first step: {} factorisations with the predictor, {} without",
        first.factorizations,
        first_off.factorizations
    );
    assert!(with.steps.iter().all(|s| s.cuts == 0));
    same_reactions(&with, &without);
}

/// The predictor carries over a topology change: the nodes stay, so the
/// last two equilibria still give the secant, and the step after a
/// remodelling starts from it too (it used to start from the last
/// equilibrium with the grips moved). On S5 remodelled at 576 cells, where
/// most steps remodel, the steps after a remodelling take 0.74 of the
/// iterations they take without the predictor (measured: 89 against 120;
/// equal, when the predictor stopped at a topology change), with the
/// same topology changes and reactions equal to 1e-9.
#[test]
fn the_predictor_carries_over_a_topology_change() {
    let scene = Stretch {
        grid: 25,
        ..monolayer::run::scene("s5-remodel").unwrap()
    };
    let with = run_stretch(&scene).unwrap();
    let without = run_stretch(&Stretch {
        predictor: false,
        ..scene.clone()
    })
    .unwrap();
    let after_remodelling = |run: &StretchRun| {
        run.steps
            .windows(2)
            .filter(|w| w[0].nodal_events + w[0].vertex_events > 0)
            .map(|w| w[1].iterations)
            .sum::<usize>()
    };
    let (on, off) = (after_remodelling(&with), after_remodelling(&without));
    assert!(
        on > 0 && 20 * on < 17 * off,
        "{on} iterations with the predictor, {off} without"
    );
    for (a, b) in with.steps.iter().zip(&without.steps) {
        assert_eq!(
            (a.nodal_events, a.vertex_events),
            (b.nodal_events, b.vertex_events)
        );
    }
    same_reactions(&with, &without);
}

/// Why every cell does not stay within 5 % at `λ_A = 5 max(k)` (spec §3
/// cites the source's "below 5 %"): the area energy `½ λ_A (A − A0)²` is
/// absolute, and on a perturbed square grid the barycentric cells' `A0`
/// range over 0.4–1.4 of the mean (a node's ring has 4 to 8 triangles,
/// depending on which way the squares' diagonals fall), so the smallest
/// cells change the most in relative terms. The worst change falls
/// steadily with `λ_A` and is below 5 % for both stiffness ratios from
/// `λ_A = 25 max(k)` (measured: 8.4 % → 6.7 % → 4.4 % with the vertex
/// network stiffer, 6.8 % → 4.1 % → 2.6 % with the nodal one; the worst
/// cell then has `A0 ≈ 0.4` of the mean).
#[test]
fn s5_area_change_falls_with_the_penalty() {
    for (kd, kv) in [(1.0, 0.1), (0.1, 1.0)] {
        let mut previous = f64::INFINITY;
        for factor in [5.0, 10.0, 25.0] {
            let run = run_stretch(&Stretch::s5(kd, kv, factor * f64::max(kd, kv))).unwrap();
            let worst = run
                .steps
                .iter()
                .map(|s| s.max_area_change)
                .fold(0.0, f64::max);
            assert!(
                worst < 0.9 * previous,
                "k_D={kd} k_V={kv} λ_A={factor}·max k: worst {worst} after {previous}"
            );
            previous = worst;
            // the worst cell at the end is one of the small ones
            let tissue = &run.tissue;
            let a0: Vec<f64> = tissue
                .topology
                .cells()
                .iter()
                .map(|c| tissue.area0[c.node as usize])
                .collect();
            let mean = a0.iter().sum::<f64>() / a0.len() as f64;
            let change = tissue
                .cell_areas(&run.state)
                .iter()
                .zip(&a0)
                .map(|(a, b)| (a / b - 1.0).abs())
                .collect::<Vec<_>>();
            let at = (0..a0.len())
                .max_by(|&i, &j| change[i].total_cmp(&change[j]))
                .unwrap();
            if factor == 25.0 || kv > kd {
                assert!(
                    a0[at] < 0.5 * mean,
                    "k_D={kd} k_V={kv} λ_A={factor}·max k: worst cell A0 {} of mean {mean}",
                    a0[at]
                );
            }
        }
        assert!(
            previous < 0.05,
            "k_D={kd} k_V={kv}: {previous} at λ_A = 25 max k"
        );
    }
}

/// S6: the whole 30 % in one step, `k_D = 1 − k_V`, tissue-boundary
/// vertices relaxed. `E_V` is measured over the relaxed (boundary) vertices,
/// where the relaxation acts; the interior vertices stay at their
/// barycentres and keep `E_V ≈ 0.5` over the whole tissue in every variant.
/// At `k_V = 1` (no nodal bars) the boundary nodes only frame relaxed
/// vertices and `λ_ξ = 1e-4` is the degenerate case: it is not asserted.
#[test]
fn s6_relaxation_sweep_trends() {
    let solve =
        |kv: f64, lxi: Option<f64>| run_stretch(&Stretch::s6(kv, lxi)).unwrap().steps[0].clone();
    let mut prev_fixed = f64::INFINITY;
    for k in 0..=10 {
        let kv = k as f64 / 10.0;
        let fixed = solve(kv, None);
        let stiff = solve(kv, Some(1e2));
        assert!(
            fixed.reaction < prev_fixed,
            "reaction must fall as k_V grows: k_V={kv}: {} ≥ {prev_fixed}",
            fixed.reaction
        );
        prev_fixed = fixed.reaction;
        assert!(
            stiff.reaction <= fixed.reaction + 1e-12,
            "k_V={kv}: λ_ξ=1e2 {} vs fixed {}",
            stiff.reaction,
            fixed.reaction
        );
        if kv == 0.0 {
            assert!(fixed.e_nodal < 1e-10, "E_D at k_V = 0: {}", fixed.e_nodal);
        } else if kv < 1.0 {
            let relaxed = solve(kv, Some(1e-4));
            assert!(
                relaxed.reaction < stiff.reaction,
                "k_V={kv}: λ_ξ=1e-4 {} vs 1e2 {}",
                relaxed.reaction,
                stiff.reaction
            );
            assert!(
                relaxed.e_vertex_boundary < fixed.e_vertex_boundary / 10.0,
                "k_V={kv}: E_V relaxed {} vs fixed {}",
                relaxed.e_vertex_boundary,
                fixed.e_vertex_boundary
            );
            assert!(fixed.e_nodal < 0.5, "E_D = {}", fixed.e_nodal);
        }
    }
}
