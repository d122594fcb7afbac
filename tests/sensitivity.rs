//! Forward parameter sensitivities of whole runs (issue #41 item 1,
//! docs/SENSITIVITY.md): `d(column)/dp` from the tangent solve and the
//! elements' AD equals central finite differences of two runs at `p ± h`
//! at every step, to 1e-6 of the largest `|d(column)/dp|` over the run.
//!
//! The runs are shortened (fewer steps, the same increments) to keep each
//! test fast; S8 keeps enough held steps that the power law's history
//! (`dL_(n+1)/dp` through its local Newton) carries the derivative.
//! The finite differences are of fourth order with `h = 10⁻³ |p|` (S8's
//! vertex `ε_c`: `10⁻²`, its small cross-effects above the runs'
//! round-off) and the
//! Newton tolerances 10⁻¹³, so that their own error (`O(h⁴)` truncation,
//! round-off / h) stays below 10⁻⁷ of the derivative.

use monolayer::elements::{Seed, SensitivityError};
use monolayer::model::{ElementSet, Model};
use monolayer::pipeline::{HookError, Hooks, Remodel};
use monolayer::prelude::*;
use monolayer::remodel::{MapNetworks, MapVariant, RestPolicy};
use monolayer::scenes::Scene;
use monolayer::scenes::stretch::{Stretch, StretchStep, run_stretch_with_hooks};
use monolayer::sensitivity::{SensitivityTable, sensitivities};
use monolayer::tissue::{AreaTransfer, Tissue};

/// The column of a stretch step by its `series.csv` name.
fn column(s: &StretchStep, c: &str) -> f64 {
    match c {
        "reaction" => s.reaction,
        "energy_nodal" => s.energies.nodal,
        "energy_vertex" => s.energies.vertex,
        "energy_area" => s.energies.area,
        "energy_xi" => s.energies.xi,
        other => {
            let name = other.trim_start_matches("energy_").replace('_', " ");
            s.energies
                .other
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, w)| *w)
                .unwrap_or_else(|| panic!("no column {other}"))
        }
    }
}

/// Tight Newton tolerances: the finite differences divide the runs'
/// convergence error by `h`.
fn tight(mut scene: Stretch) -> Stretch {
    scene.newton.tolerances.residual = Some(1e-13);
    scene.newton.tolerances.step = Some(1e-13);
    scene
}

/// Runs `scene` with `hooks` and returns its steps.
fn steps_of<H: Hooks>(scene: &Stretch, hooks: &mut H) -> Vec<StretchStep> {
    run_stretch_with_hooks(scene, hooks, &mut ())
        .expect("the run")
        .steps
}

/// Checks every column of `table` in `key` against central differences of
/// runs of `at(p ± h)`, `at(p ± 2h)` (the fourth-order stencil
/// `[8(f₊₁ − f₋₁) − (f₊₂ − f₋₂)] / 12h`, `h = relative_step · |p|`: truncation
/// `O(h⁴)`, and the runs' round-off divided by a step large enough for a
/// parameter that moves a column little); returns the largest error seen,
/// relative to the largest `|d(column)/dp|` of the run.
fn check_against_fd<H: Hooks>(
    table: &SensitivityTable,
    key: &str,
    p: f64,
    relative_step: f64,
    at: impl Fn(f64) -> (Stretch, H),
) -> f64 {
    let h = relative_step * p.abs();
    let run = |x: f64| {
        let (s, mut hooks) = at(x);
        steps_of(&s, &mut hooks)
    };
    let (p1, m1, p2, m2) = (run(p + h), run(p - h), run(p + 2.0 * h), run(p - 2.0 * h));
    assert_eq!(p1.len(), table.rows.len());
    let mut worst = 0.0f64;
    for c in &table.columns {
        let d = table.series(key, c).expect("the key and column");
        let d: Vec<f64> = d.into_iter().map(|x| x.expect("computed")).collect();
        let scale = d.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        if scale == 0.0 {
            // a column the parameter does not move: the runs agree
            for (a, b) in p1.iter().zip(&m1) {
                assert_eq!(column(a, c), column(b, c), "{key}: {c} moves");
            }
            continue;
        }
        for n in 0..d.len() {
            let f = |s: &[StretchStep]| column(&s[n], c);
            let fd = (8.0 * (f(&p1) - f(&m1)) - (f(&p2) - f(&m2))) / (12.0 * h);
            let err = (d[n] - fd).abs() / scale;
            worst = worst.max(err);
            assert!(
                err <= 1e-6,
                "{key}, {c}, step {}: sensitivity {:e}, finite differences {fd:e} \
                 (largest |d/dp| {scale:e}, error {err:e} of it)",
                n + 1,
                d[n]
            );
        }
    }
    worst
}

/// S5 (`k_D = 10 k_V`, `λ_A = 5`), 6 of its 60 steps (3 %).
fn s5_short() -> Stretch {
    let mut s = tight(Stretch::s5(1.0, 0.1, 5.0));
    s.stretch = 0.03;
    s.steps = 6;
    s
}

/// The sensitivities of `scene` in `keys`.
fn table(scene: &Stretch, keys: &str) -> SensitivityTable {
    sensitivities(&Scene::Stretch(scene.clone()), keys, &mut ()).expect("sensitivities")
}

#[test]
fn s5_reaction_and_energies_in_k_d_k_v_and_lambda_a_match_finite_differences() {
    let base = s5_short();
    let keys = "tissue.nodal[0].k,tissue.vertex[0].k,tissue.area_penalty";
    let t = table(&base, keys);
    assert_eq!(
        t.columns,
        ["reaction", "energy_nodal", "energy_vertex", "energy_area"]
    );
    assert!(t.stopped.is_none());
    // the values are the series' own
    let plain = steps_of(&base, &mut ());
    for (r, s) in t.rows.iter().zip(&plain) {
        assert_eq!(r.values[0], s.reaction);
    }
    let b = &base;
    let with = |f: fn(&mut Stretch, f64)| {
        move |p: f64| {
            let mut s = b.clone();
            f(&mut s, p);
            (s, ())
        }
    };
    let worst = [
        check_against_fd(
            &t,
            "tissue.nodal[0].k",
            1.0,
            1e-3,
            with(|s, p| s.spec.nodal.branches[0].k = p),
        ),
        check_against_fd(
            &t,
            "tissue.vertex[0].k",
            0.1,
            1e-3,
            with(|s, p| s.spec.vertex.branches[0].k = p),
        ),
        check_against_fd(
            &t,
            "tissue.area_penalty",
            5.0,
            1e-3,
            with(|s, p| s.spec.area_penalty = p),
        ),
    ];
    eprintln!("S5: largest errors (of the largest |d/dp|) k_D, k_V, λ_A: {worst:?}");
    // the reaction grows with the nodal stiffness: not a zero derivative
    let d = t.series("tissue.nodal[0].k", "reaction").unwrap();
    assert!(d.last().unwrap().unwrap() > 1e-3, "{d:?}");
}

/// S8 (power-law nodal bars, power law ∥ elastic vertex bars, `n = 4`):
/// the 10 % stretch in one step, then 8 of its 240 held steps of
/// `Δt = 0.25 s` (the nodal bars relax fast, `γ_D = 450`: history).
fn s8_short() -> Stretch {
    tight(Stretch::s8_hybrid(8))
}

#[test]
fn s8_reaction_and_energies_through_the_power_laws_history_match_finite_differences() {
    let base = s8_short();
    let keys = "tissue.nodal[0].k,tissue.nodal[0].gamma,tissue.nodal[0].eps_c,tissue.nodal[0].n,\
                tissue.vertex[0].k,tissue.vertex[0].eps_c,tissue.vertex[0].n,tissue.vertex[1].k";
    let t = table(&base, keys);
    assert_eq!(t.rows.len(), 9);
    let b = &base;
    type Set = fn(&mut Stretch, f64);
    // the differences' relative steps: 10⁻³, but larger for the vertex
    // branch's ε_c and n, which move the nodal energy by 10⁻⁸ of it (a
    // smaller step buries that in the runs' convergence error; the
    // exponent's fifth derivative, ∝ ln⁵|z|, bounds its step)
    let cases: [(&str, f64, f64, Set); 8] = [
        ("tissue.nodal[0].k", 0.0049, 1e-3, |s, p| {
            s.spec.nodal.branches[0].k = p
        }),
        ("tissue.nodal[0].gamma", 450.0, 1e-3, |s, p| {
            set_power(&mut s.spec.nodal, 0, p)
        }),
        ("tissue.nodal[0].eps_c", 0.004, 1e-3, |s, p| {
            set_power(&mut s.spec.nodal, 1, p)
        }),
        ("tissue.nodal[0].n", 4.0, 1e-3, |s, p| {
            set_power(&mut s.spec.nodal, 2, p)
        }),
        ("tissue.vertex[0].k", 0.0008, 1e-3, |s, p| {
            s.spec.vertex.branches[0].k = p
        }),
        ("tissue.vertex[0].eps_c", 0.03, 1e-2, |s, p| {
            set_power(&mut s.spec.vertex, 1, p)
        }),
        ("tissue.vertex[0].n", 4.0, 4e-3, |s, p| {
            set_power(&mut s.spec.vertex, 2, p)
        }),
        ("tissue.vertex[1].k", 0.004, 1e-3, |s, p| {
            s.spec.vertex.branches[1].k = p
        }),
    ];
    let mut worst = Vec::new();
    for (key, p, step, f) in cases {
        let e = check_against_fd(&t, key, p, step, |p| {
            let mut s = b.clone();
            f(&mut s, p);
            (s, ())
        });
        worst.push((key, e));
    }
    eprintln!("S8: largest errors (of the largest |d/dp|): {worst:?}");
    // history matters: the reaction's sensitivity to the vertex ε_c grows
    // over the hold as the slow vertex power law (γ_V = 0.15) relaxes
    let d: Vec<f64> = t
        .series("tissue.vertex[0].eps_c", "reaction")
        .unwrap()
        .into_iter()
        .map(Option::unwrap)
        .collect();
    eprintln!("S8: d(reaction)/dε_cV over the run: {d:?}");
    assert!(d[8].abs() > 2.0 * d[1].abs(), "{d:?}");
}

/// Sets field `which` (0 γ, 1 ε_c, 2 n) of the first branch's power law.
fn set_power(net: &mut monolayer::tissue::Network, which: usize, p: f64) {
    match &mut net.branches[0].material {
        monolayer::elements::law::Material::PowerLaw { gamma, eps_c, n } => {
            *[gamma, eps_c, n][which] = p;
        }
        other => panic!("not a power law: {other:?}"),
    }
}

/// A user's perimeter contractility `½ Γ P²` (tests/hooks.rs's), opted in
/// to sensitivities: its energy written once, `Γ` read through the seed —
/// `d/dΓ` comes from AD, no derivative written by hand.
struct Perimeter {
    ring: Vec<Vertex>,
    gamma: f64,
    ndofs: usize,
}

impl Perimeter {
    fn energy_in<S: Scalar>(&self, gamma: S, u: &[S]) -> S {
        let m = self.ring.len();
        let mut p = S::from(0.0);
        for k in 0..m {
            let (a, b) = (
                self.ring[k].position::<2, S>(u),
                self.ring[(k + 1) % m].position::<2, S>(u),
            );
            let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
            p += (dx * dx + dy * dy).sqrt();
        }
        p * p * gamma * 0.5
    }
}

impl Element for Perimeter {
    fn name(&self) -> &'static str {
        "perimeter"
    }
    fn ndofs(&self) -> usize {
        self.ndofs
    }
    fn energy<S: Scalar>(&self, u: &[S]) -> S {
        self.energy_in(S::from(self.gamma), u)
    }
    fn energy_with<S: Scalar>(&self, seed: &Seed<'_, S>, u: &[S]) -> Result<S, SensitivityError> {
        Ok(self.energy_in(seed.param("Gamma", self.gamma), u))
    }
}

/// The same element that does not opt in.
struct PlainPerimeter(Perimeter);

impl Element for PlainPerimeter {
    fn name(&self) -> &'static str {
        "plain_perimeter"
    }
    fn ndofs(&self) -> usize {
        self.0.ndofs
    }
    fn energy<S: Scalar>(&self, u: &[S]) -> S {
        self.0.energy(u)
    }
}

/// Adds a perimeter element (opted in or not) on every cell.
struct PerimeterHook {
    gamma: f64,
    opted_in: bool,
}

impl Hooks for PerimeterHook {
    fn add_elements(
        &mut self,
        tissue: &Tissue,
        _state: &[f64],
        model: &mut Model,
    ) -> Result<(), HookError> {
        let cells = tissue.topology.cells();
        let element = |c: &monolayer::topology::Cell| {
            let (ring, nodes, xis) = tissue.cell_ring(c.node as usize);
            let ndofs = ring.iter().map(Vertex::dof_extent::<2>).max().unwrap_or(0);
            let e = Perimeter {
                ring,
                gamma: self.gamma,
                ndofs,
            };
            (e, nodes, xis)
        };
        if self.opted_in {
            let mut set = ElementSet::on("perimeter", &tissue.dofs);
            for c in cells {
                let (e, nodes, xis) = element(c);
                set.push_nodes(e, &tissue.dofs, &nodes, &xis)?;
            }
            model.add(set)?;
        } else {
            let mut set = ElementSet::on("perimeter", &tissue.dofs);
            for c in cells {
                let (e, nodes, xis) = element(c);
                set.push_nodes(PlainPerimeter(e), &tissue.dofs, &nodes, &xis)?;
            }
            model.add(set)?;
        }
        Ok(())
    }
}

impl Hooks<Tissue<3>> for PerimeterHook {}
impl Hooks<monolayer::aggregate::Aggregate> for PerimeterHook {}

#[test]
fn a_users_element_gets_its_parameters_sensitivity_from_ad() {
    let base = s5_short();
    let gamma = 0.01;
    let mut hook = PerimeterHook {
        gamma,
        opted_in: true,
    };
    let t = sensitivities(
        &Scene::Stretch(base.clone()),
        "set[perimeter].Gamma,tissue.nodal[0].k",
        &mut hook,
    )
    .expect("sensitivities");
    assert!(
        t.columns.iter().any(|c| c == "energy_perimeter"),
        "{:?}",
        t.columns
    );
    let b = &base;
    let worst = check_against_fd(&t, "set[perimeter].Gamma", gamma, 1e-3, |g| {
        (
            b.clone(),
            PerimeterHook {
                gamma: g,
                opted_in: true,
            },
        )
    });
    eprintln!("perimeter: largest error {worst:e} of the largest |d/dΓ|");
    // the perimeter's own energy grows with Γ: ½ P² summed, ≈ 650 at the start
    let d = t
        .series("set[perimeter].Gamma", "energy_perimeter")
        .unwrap();
    assert!(d[0].unwrap() > 100.0, "{d:?}");
}

#[test]
fn an_element_that_does_not_opt_in_is_refused_by_name() {
    let mut hook = PerimeterHook {
        gamma: 0.01,
        opted_in: false,
    };
    let e = sensitivities(&Scene::Stretch(s5_short()), "tissue.nodal[0].k", &mut hook)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`plain_perimeter`") && e.contains("energy_with") && e.contains("'perimeter'"),
        "{e}"
    );
    // a parameter no element reads, a key that is no parameter: named too
    let mut hook = PerimeterHook {
        gamma: 0.01,
        opted_in: true,
    };
    let e = sensitivities(&Scene::Stretch(s5_short()), "set[perimeter].k", &mut hook)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`perimeter`") && e.contains("`k`"), "{e}");
    let e = sensitivities(
        &Scene::Stretch(s5_short()),
        "tissue.nodal[0].gamma",
        &mut (),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no `gamma`"), "{e}");
    let e = sensitivities(&Scene::Stretch(s5_short()), "set[nothing].k", &mut ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("'nothing'") && e.contains("'nodal bars'"), "{e}");
}

/// A remodelled S5: the derivatives stop at the first topology change,
/// said in the table (and in `sensitivities.csv`'s `status`), and before
/// it they are those of the fixed run. (This S5 changes its topology inside
/// its first step already: an event inside a step is recognised by the
/// model, against the one the run started with.)
#[test]
fn a_remodelled_run_says_where_its_sensitivities_stop() {
    let mut scene = s5_short();
    scene.stretch = 0.06;
    scene.steps = 6;
    scene.remodel = Some(Remodel {
        policy: RestPolicy::Refresh,
        map: Some((MapNetworks::Full, MapVariant::Consistent)),
        scope: Default::default(),
    });
    scene.spec.area_transfer = AreaTransfer::KeepPressure;
    let t = table(&scene, "tissue.nodal[0].k");
    let why = t
        .stopped
        .as_deref()
        .expect("a remodelling within 10 steps of 3 %");
    assert!(why.contains("not computed"), "{why}");
    let first = t
        .rows
        .iter()
        .position(|r| r.derivatives.is_empty())
        .expect("a row without derivatives");
    assert!(t.rows[first..].iter().all(|r| r.derivatives.is_empty()));
    let mut fixed = scene.clone();
    fixed.remodel = None;
    let f = table(&fixed, "tissue.nodal[0].k");
    for (r, q) in t.rows[..first].iter().zip(&f.rows) {
        for (a, b) in r.derivatives[0].iter().zip(&q.derivatives[0]) {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1e-12),
                "{a} vs fixed {b}"
            );
        }
    }
    let out = std::env::temp_dir().join(format!("sensitivities-{}.csv", std::process::id()));
    t.write_csv(&out).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    std::fs::remove_file(&out).ok();
    let last = text.lines().last().unwrap();
    assert!(
        last.contains("not computed: the model changed at step"),
        "{last}"
    );
    assert!(!text.contains("NaN"), "{text}");
    eprintln!("remodelled S5: derivatives for {first} step(s), then: {why}");
}
