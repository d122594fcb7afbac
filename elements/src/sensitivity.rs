//! Parameter sensitivities of an element: the seed an energy reads its
//! parameter and history through, and the error of an element that did not
//! opt in.
//!
//! Forward sensitivities of a whole run (the global layer's
//! `monolayer::sensitivity`) need, per element and per step, three
//! directional derivatives in a scalar parameter `p`: of the residual
//! (`∂g/∂p + ∂g/∂h · ḣ`, the right-hand side of `K u̇ = −…`), of the energy,
//! and of the history the step commits (`ḣ_(n+1)`, e.g. a power-law bar's
//! `dL_(n+1)/dp` through its local Newton). All three come from forward AD
//! of one function the element writes once, [`Element::energy_with`]
//! (and [`Element::next_history_with`] for an element with history): the
//! element reads each parameter through [`Seed::param`] and each history
//! value through [`Seed::history`], and the seed makes the one asked for
//! the dual direction. Nothing is hand-derived.
//!
//! An element that does not implement them fails with
//! [`SensitivityError::NotDifferentiable`], and an element asked for a
//! parameter it never read with [`SensitivityError::UnknownParameter`] —
//! never a silent zero derivative.
//!
//! [`Element::energy_with`]: crate::Element::energy_with
//! [`Element::next_history_with`]: crate::Element::next_history_with

use crate::ad::Scalar;
use std::cell::Cell;
use std::fmt;

/// A parameter differentiated: the name an element reads it by
/// ([`Seed::param`]) and the value its fields are proportional to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Param<'a> {
    /// The name (`"k"`, `"eps_c"`, `"area_penalty"`, an element's own).
    pub name: &'a str,
    /// The scene's value `p` of the parameter, when the elements' fields
    /// are proportional to it: a field of value `v` then moves by `v/p`
    /// per unit of `p`, so a field the scene scaled (an ablated bar's
    /// `k × 0.1`, a wound ring's `ε_c × 5`) keeps its factor. `None` (or
    /// `p = 0`): every field moves by 1.
    pub nominal: Option<f64>,
}

impl<'a> Param<'a> {
    /// The parameter `name`, every field moving by 1 per unit.
    pub fn unit(name: &'a str) -> Self {
        Self {
            name,
            nominal: None,
        }
    }

    /// The parameter `name` of scene value `p`, fields proportional to it.
    pub fn proportional(name: &'a str, p: f64) -> Self {
        Self {
            name,
            nominal: Some(p),
        }
    }

    /// How much a field of value `v` moves per unit of the parameter.
    #[inline]
    pub fn coefficient(&self, v: f64) -> f64 {
        match self.nominal {
            Some(p) if p != 0.0 => v / p,
            _ => 1.0,
        }
    }
}

/// The direction of one sensitivity evaluation, as an element's energy sees
/// it: which parameter is differentiated (if this element carries it), the
/// dual unit `dir` (real part 0, derivative 1), and the tangent `ḣ` of the
/// element's history (empty: a constant history).
pub struct Seed<'a, S> {
    param: Option<Param<'a>>,
    dir: S,
    history: &'a [f64],
    used: Cell<bool>,
}

impl<'a, S: Scalar> Seed<'a, S> {
    /// A seed differentiating `param` (none: only the history moves) along
    /// the dual unit `dir`, the history's tangent `history` (`ḣ`, in the
    /// order of [`Element::next_history_with`](crate::Element::next_history_with)).
    pub fn new(param: Option<Param<'a>>, dir: S, history: &'a [f64]) -> Self {
        Self {
            param,
            dir,
            history,
            used: Cell::new(false),
        }
    }

    /// `energy` of a new seed ([`Seed::new`]), checked to have read the
    /// parameter ([`Seed::check`], naming `element`): what every element's
    /// seeded evaluation does.
    pub fn evaluate<T>(
        param: Option<Param<'a>>,
        dir: S,
        history: &'a [f64],
        element: &'static str,
        energy: impl FnOnce(&Self) -> Result<T, SensitivityError>,
    ) -> Result<T, SensitivityError> {
        let seed = Self::new(param, dir, history);
        let w = energy(&seed)?;
        seed.check(element)?;
        Ok(w)
    }

    /// The parameter differentiated, if any.
    pub fn parameter(&self) -> Option<&'a str> {
        self.param.map(|p| p.name)
    }

    /// Whether `name` is the parameter differentiated.
    pub fn is(&self, name: &str) -> bool {
        self.parameter() == Some(name)
    }

    /// The element's parameter `name` of value `value` as a scalar: `value
    /// + c ε` if it is the one differentiated (`c` its
    /// [`Param::coefficient`]; the seed notes it was read), the constant
    /// `value` otherwise.
    #[inline]
    pub fn param(&self, name: &str, value: f64) -> S {
        match self.param {
            Some(p) if p.name == name => {
                self.used.set(true);
                S::from(value) + self.dir * p.coefficient(value)
            }
            _ => S::from(value),
        }
    }

    /// History value `i` of value `value` as a scalar: `value + ḣ_i ε`.
    #[inline]
    pub fn history(&self, i: usize, value: f64) -> S {
        match self.history.get(i) {
            Some(&d) if d != 0.0 => S::from(value) + self.dir * d,
            _ => S::from(value),
        }
    }

    /// `Ok` unless the seed differentiates a parameter the element never
    /// read ([`Seed::param`]): then [`SensitivityError::UnknownParameter`]
    /// naming `element`.
    pub fn check(&self, element: &'static str) -> Result<(), SensitivityError> {
        match self.param {
            Some(p) if !self.used.get() => Err(SensitivityError::UnknownParameter {
                element,
                parameter: p.name.to_string(),
            }),
            _ => Ok(()),
        }
    }
}

/// Why an element gives no sensitivity.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SensitivityError {
    /// The element (or its law) does not implement
    /// [`Element::energy_with`](crate::Element::energy_with).
    NotDifferentiable {
        /// The element's (or law's) name.
        element: &'static str,
        /// The parameter asked for, if any.
        parameter: Option<String>,
    },
    /// The element was asked for a parameter its energy does not read.
    UnknownParameter {
        /// The element's name.
        element: &'static str,
        /// The parameter.
        parameter: String,
    },
    /// The element's history tangent `ḣ` is not of its history's length.
    HistoryLength {
        /// The element's name.
        element: &'static str,
        /// Its history's length.
        expected: usize,
        /// The length given.
        given: usize,
    },
}

impl fmt::Display for SensitivityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SensitivityError::NotDifferentiable { element, parameter } => {
                let p = parameter
                    .as_deref()
                    .map_or(String::new(), |p| format!(" in `{p}`"));
                write!(
                    f,
                    "element `{element}` gives no sensitivity{p}: it does not implement \
                     Element::energy_with (write its energy once with its parameters and history \
                     read through the Seed; docs/SENSITIVITY.md)"
                )
            }
            SensitivityError::UnknownParameter { element, parameter } => write!(
                f,
                "element `{element}` has no parameter `{parameter}` (its energy_with never read \
                 it): name one it reads through Seed::param"
            ),
            SensitivityError::HistoryLength {
                element,
                expected,
                given,
            } => write!(
                f,
                "element `{element}` has {expected} history values, the tangent given {given}"
            ),
        }
    }
}

impl std::error::Error for SensitivityError {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law::{Active, AnyLaw, Elastic, Maxwell, PowerLaw};
    use crate::{CellArea, Element, NodalBar, Vertex, VertexBar};

    /// The laws of the tests with parameters `(k, γ, ε_c, n)` and history
    /// `(L_n, l_n)`.
    fn law(kind: usize, p: [f64; 4], h: [f64; 2]) -> AnyLaw {
        let [k, gamma, eps_c, n] = p;
        match kind {
            0 => AnyLaw::Elastic(Elastic::new(k, h[0])),
            1 => AnyLaw::Active(
                Active::new(k, gamma, eps_c, 0.5, 0.3, 1.0)
                    .unwrap()
                    .with_history(h[0], h[1])
                    .unwrap(),
            ),
            _ => AnyLaw::PowerLaw(
                PowerLaw::new(k, gamma, eps_c, n, 0.5, 0.4, 1.0)
                    .unwrap()
                    .with_history(h[0], h[1])
                    .unwrap(),
            ),
        }
    }

    const NAMES: [&str; 4] = ["k", "gamma", "eps_c", "n"];

    fn residual(e: &impl Element, u: &[f64]) -> Vec<f64> {
        let n = e.ndofs();
        let (mut g, mut h) = (vec![0.0; n], vec![0.0; n * n]);
        e.evaluate(crate::EvalPath::Fast, u, &mut g, &mut h);
        g
    }

    /// ġ, dW/dp and ḣ_(n+1) of a nodal and a vertex bar of every opted-in
    /// law equal central differences in each parameter and in each
    /// history value, to 1e-7 relative.
    #[test]
    fn bar_sensitivities_match_central_differences() {
        let p0 = [2.0, 0.8, 0.1, 4.0];
        let h0 = [1.05, 1.1];
        let u = [1.3, 0.2, 0.0, 0.05];
        for kind in 0..3 {
            let bar = |p: [f64; 4], h: [f64; 2]| NodalBar::new(law(kind, p, h));
            let vbar = |p: [f64; 4], h: [f64; 2]| {
                VertexBar::new(Vertex::at_node(0), Vertex::at_node(1), law(kind, p, h))
            };
            let base = bar(p0, h0);
            let m = base.history_len();
            // directions: each parameter the law has, then each history value
            let mut dirs: Vec<(Option<Param>, [f64; 4], [f64; 2])> = Vec::new();
            for (i, name) in NAMES.iter().enumerate().take(match kind {
                0 => 1,
                1 => 3,
                _ => 4,
            }) {
                let mut dp = [0.0; 4];
                dp[i] = 1.0;
                dirs.push((Some(Param::unit(name)), dp, [0.0; 2]));
            }
            for j in 0..m {
                let mut dh = [0.0; 2];
                dh[j] = 1.0;
                dirs.push((None, [0.0; 4], dh));
            }
            for (param, dp, dh) in dirs {
                let at = |s: f64| {
                    (
                        std::array::from_fn(|i| p0[i] + s * dp[i]),
                        std::array::from_fn(|i| h0[i] + s * dh[i]),
                    )
                };
                let step = 1e-5;
                let (pp, hp) = at(step);
                let (pm, hm) = at(-step);
                let hdot: &[f64] = if m == 0 { &[] } else { &dh[..m] };
                for which in 0..2 {
                    let (mut gd, fd_g, w_dot, fd_w);
                    if which == 0 {
                        gd = vec![0.0; 4];
                        w_dot = base.residual_sensitivity(param, hdot, &u, &mut gd).unwrap();
                        let (gp, gm) = (residual(&bar(pp, hp), &u), residual(&bar(pm, hm), &u));
                        fd_g = (0..4)
                            .map(|a| (gp[a] - gm[a]) / (2.0 * step))
                            .collect::<Vec<_>>();
                        fd_w = (bar(pp, hp).energy(&u) - bar(pm, hm).energy(&u)) / (2.0 * step);
                    } else {
                        let vb = vbar(p0, h0);
                        gd = vec![0.0; vb.ndofs()];
                        w_dot = vb.residual_sensitivity(param, hdot, &u, &mut gd).unwrap();
                        let (gp, gm) = (residual(&vbar(pp, hp), &u), residual(&vbar(pm, hm), &u));
                        fd_g = (0..4).map(|a| (gp[a] - gm[a]) / (2.0 * step)).collect();
                        fd_w = (vbar(pp, hp).energy(&u) - vbar(pm, hm).energy(&u)) / (2.0 * step);
                    }
                    let scale = fd_g.iter().fold(1e-3f64, |a, b| a.max(b.abs()));
                    for a in 0..4 {
                        assert!(
                            (gd[a] - fd_g[a]).abs() <= 1e-7 * scale,
                            "law {kind} {param:?} {dh:?} bar {which}: ġ[{a}] {} vs FD {}",
                            gd[a],
                            fd_g[a]
                        );
                    }
                    assert!(
                        (w_dot - fd_w).abs() <= 1e-7 * fd_w.abs().max(1e-3),
                        "law {kind} {param:?}: dW {w_dot} vs FD {fd_w}"
                    );
                }
                // the committed history along u̇ too
                if m > 0 {
                    let u_dot = [0.3, -0.2, 0.1, 0.4];
                    let mut hd = [0.0; 2];
                    base.history_sensitivity(param, hdot, &u, &u_dot, &mut hd)
                        .unwrap();
                    let commit = |s: f64| {
                        let (p, h) = at(s);
                        let mut b = bar(p, h);
                        let us: Vec<f64> = (0..4).map(|a| u[a] + s * u_dot[a]).collect();
                        b.commit(&us);
                        match b.law {
                            AnyLaw::Active(l) => [l.rest, l.length],
                            AnyLaw::PowerLaw(l) => [l.rest, l.length],
                            _ => unreachable!("only laws with history"),
                        }
                    };
                    let (cp, cm) = (commit(step), commit(-step));
                    for j in 0..2 {
                        let fd = (cp[j] - cm[j]) / (2.0 * step);
                        assert!(
                            (hd[j] - fd).abs() <= 1e-7 * fd.abs().max(1e-3),
                            "law {kind} {param:?} {dh:?}: ḣ[{j}] {} vs FD {fd}",
                            hd[j]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_seeded_energy_is_the_energy() {
        let u = [1.3, 0.2, 0.0, 0.05];
        for kind in 0..3 {
            let bar = NodalBar::new(law(kind, [2.0, 0.8, 0.1, 4.0], [1.05, 1.1]));
            let seed = Seed::new(None, 0.0, &[]);
            assert_eq!(bar.energy_with(&seed, &u).unwrap(), bar.energy(&u));
        }
    }

    #[test]
    fn an_area_penalty_differentiates_in_its_lambda() {
        let e = |l: f64| CellArea::polygon(4, l, 0.8);
        let u = [0.0, 0.0, 1.1, 0.0, 1.0, 0.95, -0.05, 1.0];
        let mut gd = [0.0; 8];
        e(3.0)
            .residual_sensitivity(Some(Param::unit("area_penalty")), &[], &u, &mut gd)
            .unwrap();
        let (gp, gm) = (residual(&e(3.0 + 1e-6), &u), residual(&e(3.0 - 1e-6), &u));
        for a in 0..8 {
            let fd = (gp[a] - gm[a]) / 2e-6;
            assert!((gd[a] - fd).abs() < 1e-8, "{a}: {} vs {fd}", gd[a]);
        }
    }

    /// A field the scene scaled keeps its factor: a bar of `k = 0.3` in a
    /// network of `k = 3` (an ablated bar, `× 0.1`) moves by 0.1 per unit.
    #[test]
    fn a_proportional_parameter_keeps_the_fields_factor() {
        let u = [1.3, 0.2, 0.0, 0.05];
        let bar = NodalBar::new(Elastic::new(0.3, 1.0));
        let (mut unit, mut prop) = ([0.0; 4], [0.0; 4]);
        bar.residual_sensitivity(Some(Param::unit("k")), &[], &u, &mut unit)
            .unwrap();
        bar.residual_sensitivity(Some(Param::proportional("k", 3.0)), &[], &u, &mut prop)
            .unwrap();
        for a in 0..4 {
            assert!(
                (prop[a] - 0.1 * unit[a]).abs() <= 1e-15 * unit[a].abs(),
                "{a}"
            );
        }
        assert!(unit[0].abs() > 0.1);
    }

    /// A law that does not opt in (Maxwell), a parameter an element does
    /// not have: errors naming them, never a zero.
    #[test]
    fn what_does_not_opt_in_fails_by_name() {
        let u = [1.3, 0.2, 0.0, 0.05];
        let mut gd = [0.0; 4];
        let m = NodalBar::new(Maxwell::new(1.0, 2.0, 0.5, 0.1, 1.0).unwrap());
        let e = m
            .residual_sensitivity(Some(Param::unit("k")), &[], &u, &mut gd)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`maxwell`") && e.contains("`k`"), "{e}");
        let b = NodalBar::new(Elastic::new(1.0, 1.0));
        let e = b
            .residual_sensitivity(Some(Param::unit("gamma")), &[], &u, &mut gd)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`nodal_bar`") && e.contains("`gamma`"), "{e}");
        let e = b
            .residual_sensitivity(None, &[1.0], &u, &mut gd)
            .unwrap_err()
            .to_string();
        assert!(e.contains("history"), "{e}");
    }
}
