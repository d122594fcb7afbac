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

use monolayer::pipeline::Hooks;
use monolayer::scenes::Scene;
use monolayer::scenes::stretch::{Stretch, StretchStep, run_stretch_with_hooks};
use monolayer::sensitivity::{SensitivityTable, sensitivities};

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
