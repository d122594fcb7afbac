//! The tangent checker: hand vs AD vs finite differences, for any element.
//!
//! For an element at a local state `u` it measures
//!
//! * hand vs AD — the hand-derived residual and tangent
//!   ([`Element::evaluate_hand`]) against the element's AD path;
//! * AD vs full AD — the element's AD path (often the chain rule through a
//!   scalar piece) against plain forward AD of its energy over every DOF pair;
//! * AD vs finite differences — the AD residual against central differences
//!   of the energy, the AD tangent against central differences of the AD
//!   residual.
//!
//! Errors are relative: `‖a − b‖∞ / max(‖a‖∞, ‖b‖∞)` (0 when both vanish).
//! A user checks an element with one call:
//!
//! ```
//! use monolayer_elements::{check, NodalBar, law::Elastic};
//! let bar = NodalBar::new(Elastic::new(1.0, 1.0));
//! let states = [vec![0.0, 0.0, 1.3, 0.2], vec![0.1, -0.4, 0.9, 0.7]];
//! let report = check::check_states("my bar", states.iter().map(|u| (&bar, u.as_slice())));
//! assert!(report.passes(&check::Bounds::default()), "{report}");
//! ```

use crate::ad::{MAX_DOFS, full_hessian};
use crate::element::Element;
use std::fmt;

/// Bounds on the relative errors a check accepts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Hand vs AD and AD vs full AD (both exact derivations): default 1e-10.
    pub exact: f64,
    /// AD vs central finite differences: default 1e-6.
    pub finite_difference: f64,
}

impl Default for Bounds {
    fn default() -> Self {
        Self {
            exact: 1e-10,
            finite_difference: 1e-6,
        }
    }
}

/// The measured relative errors at one state (or the worst over many).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    /// Hand vs AD residual; `None` when the element has no hand path.
    pub residual_hand_ad: Option<f64>,
    /// Hand vs AD tangent; `None` when the element has no hand path.
    pub tangent_hand_ad: Option<f64>,
    /// AD path vs full AD, residual.
    pub residual_ad_full: f64,
    /// AD path vs full AD, tangent.
    pub tangent_ad_full: f64,
    /// AD residual vs central differences of the energy.
    pub residual_ad_fd: f64,
    /// AD tangent vs central differences of the AD residual.
    pub tangent_ad_fd: f64,
    /// Hand vs AD energy, relative; `None` without a hand path.
    pub energy_hand_ad: Option<f64>,
}

impl Errors {
    /// Whether every error is within `b`. NaN never passes.
    pub fn within(&self, b: &Bounds) -> bool {
        let ok = |e: f64, bound: f64| e <= bound;
        let opt = |e: Option<f64>, bound: f64| e.is_none_or(|e| ok(e, bound));
        opt(self.residual_hand_ad, b.exact)
            && opt(self.tangent_hand_ad, b.exact)
            && opt(self.energy_hand_ad, b.exact)
            && ok(self.residual_ad_full, b.exact)
            && ok(self.tangent_ad_full, b.exact)
            && ok(self.residual_ad_fd, b.finite_difference)
            && ok(self.tangent_ad_fd, b.finite_difference)
    }

    /// The element-wise maximum of two error sets (NaN wins).
    fn worst(self, o: Errors) -> Errors {
        let m = |a: f64, b: f64| {
            if a.is_nan() || b.is_nan() {
                f64::NAN
            } else {
                a.max(b)
            }
        };
        let mo = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => Some(m(a, b)),
            (a, b) => a.or(b),
        };
        Errors {
            residual_hand_ad: mo(self.residual_hand_ad, o.residual_hand_ad),
            tangent_hand_ad: mo(self.tangent_hand_ad, o.tangent_hand_ad),
            energy_hand_ad: mo(self.energy_hand_ad, o.energy_hand_ad),
            residual_ad_full: m(self.residual_ad_full, o.residual_ad_full),
            tangent_ad_full: m(self.tangent_ad_full, o.tangent_ad_full),
            residual_ad_fd: m(self.residual_ad_fd, o.residual_ad_fd),
            tangent_ad_fd: m(self.tangent_ad_fd, o.tangent_ad_fd),
        }
    }
}

/// Relative error `‖a − b‖∞ / max(‖a‖∞, ‖b‖∞)`, 0 when both are zero, NaN
/// when either holds a NaN.
pub fn relative_error(a: &[f64], b: &[f64]) -> f64 {
    relative_error_above(a, b, 0.0)
}

/// [`relative_error`] against at least `floor`: `‖a − b‖∞ / max(‖a‖∞,
/// ‖b‖∞, floor)`.
pub fn relative_error_above(a: &[f64], b: &[f64], floor: f64) -> f64 {
    let (mut num, mut den) = (0.0f64, floor);
    for (&x, &y) in a.iter().zip(b) {
        if !(x.is_finite() && y.is_finite()) {
            return f64::NAN;
        }
        num = num.max((x - y).abs());
        den = den.max(x.abs()).max(y.abs());
    }
    if num == 0.0 { 0.0 } else { num / den }
}

/// Measures every error of `e` at the local state `u`.
pub fn check_at<E: Element>(e: &E, u: &[f64]) -> Errors {
    let n = e.ndofs();
    assert_eq!(u.len(), n, "state length does not match the element's DOFs");
    let mut buf = Buffers::new(n);
    let w_ad = e.evaluate_ad(u, &mut buf.g_ad, &mut buf.h_ad);
    full_hessian(|x| e.energy(x), u, &mut buf.g_full, &mut buf.h_full);
    let hand = e.evaluate_hand(u, &mut buf.g_hand, &mut buf.h_hand);
    // a residual-only path must agree with the AD residual too
    let mut g_only = vec![0.0; n];
    let residual_only = e
        .evaluate_residual(u, &mut g_only)
        .map(|w| relative_error(&g_only, &buf.g_ad).max(relative_error(&[w], &[w_ad])));
    let (residual_hand_ad, tangent_hand_ad, energy_hand_ad) = match hand {
        Some(w) => (
            Some(relative_error(&buf.g_hand, &buf.g_ad)),
            Some(relative_error(&buf.h_hand, &buf.h_ad)),
            Some(relative_error(&[w], &[w_ad])),
        ),
        None => (None, None, None),
    };
    // Central differences: of the energy for the residual, of the AD
    // residual for the tangent.
    let mut x = u.to_vec();
    let (mut gp, mut gm, mut hp) = (vec![0.0; n], vec![0.0; n], vec![0.0; n * n]);
    for i in 0..n {
        let step_w = 1e-5 * u[i].abs().max(1.0);
        x[i] = u[i] + step_w;
        let wp = e.energy(&x);
        x[i] = u[i] - step_w;
        let wm = e.energy(&x);
        buf.g_fd[i] = (wp - wm) / (2.0 * step_w);
        let step_g = 1e-6 * u[i].abs().max(1.0);
        x[i] = u[i] + step_g;
        e.evaluate_ad(&x, &mut gp, &mut hp);
        x[i] = u[i] - step_g;
        e.evaluate_ad(&x, &mut gm, &mut hp);
        x[i] = u[i];
        for j in 0..n {
            buf.h_fd[j * n + i] = (gp[j] - gm[j]) / (2.0 * step_g);
        }
    }
    let residual_hand_ad = match (residual_hand_ad, residual_only) {
        (Some(a), Some(b)) => Some(if a.is_nan() || b.is_nan() {
            f64::NAN
        } else {
            a.max(b)
        }),
        (a, b) => a.or(b),
    };
    Errors {
        residual_hand_ad,
        tangent_hand_ad,
        energy_hand_ad,
        residual_ad_full: relative_error(&buf.g_ad, &buf.g_full),
        tangent_ad_full: relative_error(&buf.h_ad, &buf.h_full),
        // at a stress-free state the residual is 0 and a difference
        // quotient's round-off is all there is: measured against the
        // residual the tangent gives over the difference step too
        residual_ad_fd: relative_error_above(&buf.g_ad, &buf.g_fd, fd_residual_floor(&buf.h_ad, u)),
        tangent_ad_fd: relative_error(&buf.h_ad, &buf.h_fd),
    }
}

/// The smallest residual a difference quotient of the energy is judged
/// against: the one the tangent `h` (`n × n`) gives to a displacement of
/// `10⁻³ max(1, ‖u‖∞)`, `‖h‖∞ · 10⁻³ max(1, ‖u‖∞)`. The quotient's
/// truncation error, `(10⁻⁵ |u|)² W‴/6`, is then `~10⁻⁸` of it, where
/// against a vanishing residual (a stress-free state) it would be all
/// there is.
fn fd_residual_floor(h: &[f64], u: &[f64]) -> f64 {
    let h_max = h.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let u_max = u.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    h_max * 1e-3 * u_max
}

struct Buffers {
    g_ad: Vec<f64>,
    h_ad: Vec<f64>,
    g_full: Vec<f64>,
    h_full: Vec<f64>,
    g_hand: Vec<f64>,
    h_hand: Vec<f64>,
    g_fd: Vec<f64>,
    h_fd: Vec<f64>,
}

impl Buffers {
    fn new(n: usize) -> Self {
        assert!(n <= MAX_DOFS);
        let (v, m) = (vec![0.0; n], vec![0.0; n * n]);
        Self {
            g_ad: v.clone(),
            h_ad: m.clone(),
            g_full: v.clone(),
            h_full: m.clone(),
            g_hand: v.clone(),
            h_hand: m.clone(),
            g_fd: v,
            h_fd: m,
        }
    }
}

/// The result of checking one kind of element over many states.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// What was checked.
    pub label: String,
    /// How many states.
    pub samples: usize,
    /// The worst of each error over all states.
    pub worst: Errors,
    /// Index of the state with the worst hand-vs-AD or AD-vs-FD error
    /// (whichever is furthest above its bound, relatively).
    pub worst_sample: usize,
    /// Whether the element has a hand path.
    pub has_hand: bool,
}

impl Report {
    /// Whether every state passed `bounds`.
    pub fn passes(&self, bounds: &Bounds) -> bool {
        self.samples > 0 && self.worst.within(bounds)
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let o = |e: Option<f64>| e.map_or("      –".to_string(), |e| format!("{e:8.1e}"));
        let w = &self.worst;
        write!(
            f,
            "{:<34} {:>5}  hand/AD g {} H {}  AD/full g {:8.1e} H {:8.1e}  AD/FD g {:8.1e} H {:8.1e}  (worst #{})",
            self.label,
            self.samples,
            o(w.residual_hand_ad),
            o(w.tangent_hand_ad),
            w.residual_ad_full,
            w.tangent_ad_full,
            w.residual_ad_fd,
            w.tangent_ad_fd,
            self.worst_sample
        )
    }
}

/// Checks an element kind over a list of `(element, state)` pairs.
pub fn check_states<'a, E: Element + 'a>(
    label: &str,
    cases: impl IntoIterator<Item = (&'a E, &'a [f64])>,
) -> Report {
    let bounds = Bounds::default();
    let mut worst = Errors::default();
    let (mut worst_sample, mut worst_score, mut samples, mut has_hand) = (0, -1.0, 0, false);
    for (k, (e, u)) in cases.into_iter().enumerate() {
        let errs = check_at(e, u);
        has_hand |= errs.residual_hand_ad.is_some();
        let score = [
            errs.residual_hand_ad.unwrap_or(0.0) / bounds.exact,
            errs.tangent_hand_ad.unwrap_or(0.0) / bounds.exact,
            errs.residual_ad_full / bounds.exact,
            errs.tangent_ad_full / bounds.exact,
            errs.residual_ad_fd / bounds.finite_difference,
            errs.tangent_ad_fd / bounds.finite_difference,
        ]
        .into_iter()
        .fold(
            0.0f64,
            |a, b| if b.is_nan() { f64::INFINITY } else { a.max(b) },
        );
        if score > worst_score {
            (worst_score, worst_sample) = (score, k);
        }
        worst = worst.worst(errs);
        samples += 1;
    }
    Report {
        label: label.to_string(),
        samples,
        worst,
        worst_sample,
        has_hand,
    }
}

/// Random local configurations of every built-in element, for the checker
/// and the benchmarks.
pub mod samples;

/// Checks every built-in element over `n` seeded random states each.
pub fn check_builtin(n: usize, seed: u64) -> Vec<Report> {
    use samples::*;
    let mut reports = Vec::new();
    let mut rng = rng(seed);
    macro_rules! run {
        ($label:expr, $gen:expr) => {{
            let cases: Vec<_> = (0..n).map(|_| $gen(&mut rng)).collect();
            reports.push(check_states(
                $label,
                cases.iter().map(|(e, u)| (e, u.as_slice())),
            ));
        }};
    }
    run!("nodal_bar (elastic)", nodal_bar);
    run!("vertex_bar (fixed ξ)", |r: &mut Rng| vertex_bar(r, 0));
    run!("vertex_bar (one ξ relaxed)", |r: &mut Rng| vertex_bar(
        r, 1
    ));
    run!("vertex_bar (both ξ relaxed)", |r: &mut Rng| vertex_bar(
        r, 2
    ));
    run!("cell_area (fixed ξ, ring 4–12)", |r: &mut Rng| cell_area(
        r, 0.0
    ));
    run!("cell_area (relaxed ξ, ring 4–12)", |r: &mut Rng| {
        cell_area(r, 0.5)
    });
    run!("polygon area (plain nodes, 3–12)", polygon_area);
    run!("nodal_bar 3D (elastic)", nodal_bar_3d);
    run!("vertex_bar 3D (fixed ξ)", |r: &mut Rng| vertex_bar_3d(
        r, 0
    ));
    run!("vertex_bar 3D (both ξ relaxed)", |r: &mut Rng| {
        vertex_bar_3d(r, 2)
    });
    run!("cell_area 3D (fixed ξ, ring 4–12)", |r: &mut Rng| {
        cell_area_3d(r, 0.0)
    });
    run!("cell_area 3D (relaxed ξ, ring 4–12)", |r: &mut Rng| {
        cell_area_3d(r, 0.5)
    });
    run!("xi_penalty", xi_penalty);
    run!("nodal_load", nodal_load);
    run!("point_spring 3D", point_spring_3d);
    reports.extend(law_samples::check_laws(n, seed));
    reports
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NodalBar, law::Elastic};

    /// A bar whose hand tangent is wrong by 1e-6 in one entry.
    struct Broken(NodalBar<Elastic>);
    impl Element for Broken {
        fn name(&self) -> &'static str {
            "broken"
        }
        fn ndofs(&self) -> usize {
            4
        }
        fn energy<D: crate::Scalar>(&self, u: &[D]) -> D {
            self.0.energy(u)
        }
        fn evaluate_ad(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
            self.0.evaluate_ad(u, g, h)
        }
        fn evaluate_hand(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> Option<f64> {
            let w = self.0.evaluate_hand(u, g, h)?;
            h[1] *= 1.0 + 1e-6;
            Some(w)
        }
    }

    #[test]
    fn every_builtin_element_passes() {
        for r in check_builtin(50, 7) {
            assert!(r.passes(&Bounds::default()), "{r}");
        }
    }

    #[test]
    fn a_broken_hand_tangent_is_caught() {
        let e = Broken(NodalBar::new(Elastic::new(1.0, 1.0)));
        let u = [0.1, 0.2, 1.4, 0.9];
        let report = check_states("broken", [(&e, &u[..])]);
        assert!(!report.passes(&Bounds::default()));
        let t = report.worst.tangent_hand_ad.unwrap();
        assert!(t > 1e-8 && t < 1e-5, "{t}");
        // and the same element without the defect passes
        let ok = check_states("ok", [(&e.0, &u[..])]);
        assert!(ok.passes(&Bounds::default()), "{ok}");
    }

    #[test]
    fn a_stress_free_bar_passes_and_a_wrong_residual_there_is_caught() {
        // zero residual: the difference quotient's round-off is measured
        // against the tangent's scale, not against 0
        let e = NodalBar::new(Elastic::new(3.0, 1.25));
        let u = [0.1, 0.2, 0.85, 1.2]; // length 1.25
        let report = check_states("stress-free", [(&e, &u[..])]);
        assert!(report.passes(&Bounds::default()), "{report}");
        assert!(report.worst.residual_ad_fd < 1e-7, "{report}");
        // a bar whose energy is off by a small linear term has a residual
        // the differences see at the same state
        let off = check_at(&Shifted(e), &u);
        assert!(off.residual_ad_fd > 1e-4, "{off:?}");
    }

    /// A bar with `10⁻⁵ x₀` added to its energy but not to its AD
    /// residual: a residual error at the stress-free state.
    struct Shifted(NodalBar<Elastic>);

    impl Element for Shifted {
        fn name(&self) -> &'static str {
            "shifted"
        }
        fn ndofs(&self) -> usize {
            4
        }
        fn energy<D: crate::Scalar>(&self, u: &[D]) -> D {
            self.0.energy(u) + u[0] * 1e-5
        }
        fn evaluate_ad(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
            self.0.evaluate_ad(u, g, h)
        }
    }

    #[test]
    fn nan_never_passes() {
        let e = NodalBar::new(Elastic::new(1.0, 1.0));
        let u = [0.0, 0.0, 0.0, 0.0]; // zero length: direction undefined
        let report = check_states("zero length", [(&e, &u[..])]);
        assert!(!report.passes(&Bounds::default()));
    }
}
pub mod law_samples;
