//! Seeded random states of nodal bars with every rheological law, for the
//! tangent checker: parameters over decades, random history, random current
//! length, both sides of the homeostatic strain, fractional exponents.

use super::samples::{Rng, rng};
use super::{Report, check_states};
use crate::NodalBar;
use crate::law::{Active, BarLaw, Dashpot, Maxwell, PowerLaw};
use rand::Rng as _;

fn log_uniform(r: &mut Rng, lo: f64, hi: f64) -> f64 {
    r.random_range(lo.ln()..hi.ln()).exp()
}

/// A θ: ½ or 1 (the schemes in use) or anything in `(0, 1]`.
fn theta(r: &mut Rng) -> f64 {
    match r.random_range(0..3) {
        0 => 0.5,
        1 => 1.0,
        _ => r.random_range(0.05..=1.0),
    }
}

/// A current length `rest · (1 + x)`, `x` uniform in `strains`, redrawn
/// while the bar's stress measure `stress(l)` (a strain) is below 1e-3 in
/// magnitude: there the residual is tiny beside the tangent and central
/// differences with the checker's steps (1e-5) cannot resolve it — a
/// limit of the check, not of the law.
fn length_away_from_zero(
    r: &mut Rng,
    rest: f64,
    strains: std::ops::Range<f64>,
    stress: impl Fn(f64) -> f64,
) -> f64 {
    loop {
        let l = rest * (1.0 + r.random_range(strains.clone()));
        if stress(l).abs() >= 1e-3 {
            return l;
        }
    }
}

/// The local state of a bar of length `l`, randomly placed and oriented.
fn bar_state(r: &mut Rng, l: f64) -> Vec<f64> {
    let t = r.random_range(0.0..std::f64::consts::TAU);
    let x0 = [r.random_range(-1.0..1.0), r.random_range(-1.0..1.0)];
    vec![x0[0] + l * t.cos(), x0[1] + l * t.sin(), x0[0], x0[1]]
}

/// An active bar: `k` over 1e-2–1e2, `γΔt` over 1e-3–1e1, `ε_c` in
/// [−0.2, 0.8], history and current strains in [−0.3, 0.6]. For `θ < 1`
/// the step is kept short enough (`(1−θ) γ Δt (1+ε_c) < 1`) for a positive
/// rest length.
pub fn active(r: &mut Rng) -> (NodalBar<Active>, Vec<f64>) {
    let (k, eps_c, th) = (
        log_uniform(r, 0.01, 100.0),
        r.random_range(-0.2..0.8),
        theta(r),
    );
    let gamma = log_uniform(r, 1e-3, 10.0);
    let max_gdt = if th < 1.0 {
        (0.9 / ((1.0 - th) * (1.0 + eps_c))).min(10.0)
    } else {
        10.0
    };
    let dt = log_uniform(r, 1e-3, max_gdt) / gamma;
    let rest = r.random_range(0.3..2.0);
    let length = rest * (1.0 + r.random_range(-0.3..0.6));
    let law = Active::new(k, gamma, eps_c, th, dt, rest)
        .and_then(|a| a.with_history(rest, length))
        .expect("valid sample parameters");
    let l = length_away_from_zero(r, law.rest_length(length), -0.3..0.6, |l| {
        l / law.rest_length(l) - 1.0
    });
    (NodalBar::new(law), bar_state(r, l))
}

/// A power-law bar: `n` in {1, 1.3, 2, 4, 6.4} or uniform in [1, 8];
/// `k` over 1e-3–1e2, `γΔt` over 1e-3–10 (≤ 2 for `θ < 1`, so that the
/// local equation has a root), `ε_c` in [0, 0.3], history and current
/// strains in [−0.2, 0.5] — so `ε < ε_c` and `ε > ε_c` both occur (for
/// `n < 2`, not within 1e-2 of `ε_c`, where the tangent is singular).
pub fn power_law(r: &mut Rng) -> (NodalBar<PowerLaw>, Vec<f64>) {
    let n = match r.random_range(0..6) {
        0 => 1.0,
        1 => 1.3,
        2 => 2.0,
        3 => 4.0,
        4 => 6.4,
        _ => r.random_range(1.0..8.0),
    };
    let (k, eps_c, th) = (
        log_uniform(r, 1e-3, 100.0),
        r.random_range(0.0..0.3),
        theta(r),
    );
    let gamma = log_uniform(r, 1e-2, 1e3);
    let dt = log_uniform(r, 1e-3, if th < 1.0 { 2.0 } else { 10.0 }) / gamma;
    let rest = r.random_range(0.3..2.0);
    let length = rest * (1.0 + r.random_range(-0.2..0.5));
    let law = PowerLaw::new(k, gamma, eps_c, n, th, dt, rest)
        .and_then(|p| p.with_history(rest, length))
        .expect("valid sample parameters");
    // For n < 2 the tangent is singular at the homeostatic strain
    // (s'' ∝ |ε − ε_c|^(n−2)): keep |ε − ε_c| ≥ 1e-2 there too.
    let l = length_away_from_zero(r, law.rest, -0.2..0.5, |l| {
        let eps = l / law.rest_length(l) - 1.0;
        if n < 2.0 {
            eps.abs().min(0.1 * (eps - eps_c).abs())
        } else {
            eps
        }
    });
    (NodalBar::new(law), bar_state(r, l))
}

/// A Maxwell bar: `k` over 1e-2–1e2, `kΔt/η` over 1e-3–1e2, random
/// committed strain and stress.
pub fn maxwell(r: &mut Rng) -> (NodalBar<Maxwell>, Vec<f64>) {
    let k = log_uniform(r, 0.01, 100.0);
    let eta = log_uniform(r, 0.01, 100.0);
    let dt = log_uniform(r, 1e-3, 1e2) * eta / k;
    let rest = r.random_range(0.3..2.0);
    let strain = r.random_range(-0.3..0.6);
    let stress = k * r.random_range(-0.5..0.5);
    let law = Maxwell::new(k, eta, theta(r), dt, rest)
        .and_then(|m| m.with_history(strain, stress))
        .expect("valid sample parameters");
    let l = length_away_from_zero(r, rest, -0.3..0.6, |l| law.stress_at(l) / k);
    (NodalBar::new(law), bar_state(r, l))
}

/// A dashpot: `η` and `Δt` over decades, `l_n` and `l` around `L_0`.
pub fn dashpot(r: &mut Rng) -> (NodalBar<Dashpot>, Vec<f64>) {
    let rest = r.random_range(0.3..2.0);
    let law = Dashpot::new(
        log_uniform(r, 0.01, 100.0),
        log_uniform(r, 1e-3, 10.0),
        rest,
    )
    .and_then(|d| d.with_length(rest * (1.0 + r.random_range(-0.3..0.6))))
    .expect("valid sample parameters");
    let l = length_away_from_zero(r, rest, -0.3..0.6, |l| (l - law.length) / rest);
    (NodalBar::new(law), bar_state(r, l))
}

/// Checks a nodal bar with every rheological law over `n` seeded random
/// states each (hand vs AD, AD vs full AD, AD vs finite differences).
pub fn check_laws(n: usize, seed: u64) -> Vec<Report> {
    let mut r = rng(seed);
    let mut reports = Vec::new();
    macro_rules! run {
        ($label:expr, $gen:expr) => {{
            let cases: Vec<_> = (0..n).map(|_| $gen(&mut r)).collect();
            reports.push(check_states(
                $label,
                cases.iter().map(|(e, u)| (e, u.as_slice())),
            ));
        }};
    }
    run!("nodal_bar (active)", active);
    run!("nodal_bar (power law)", power_law);
    run!("nodal_bar (maxwell)", maxwell);
    run!("nodal_bar (dashpot)", dashpot);
    reports
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::Bounds;

    #[test]
    fn every_law_passes() {
        for report in check_laws(400, 11) {
            assert!(report.passes(&Bounds::default()), "{report}");
            assert!(report.has_hand, "{report}");
        }
    }

    /// The teaching variant of the active law (∂L/∂l dropped from the hand
    /// tangent) is caught by the checker, and only in the tangent.
    #[test]
    fn the_inconsistent_active_tangent_is_caught() {
        let mut r = rng(3);
        let cases: Vec<_> = (0..20)
            .map(|_| {
                let (mut bar, u) = active(&mut r);
                bar.law.consistent = false;
                bar.law.gamma = 1.0;
                bar.law.dt = 1.0;
                bar.law.theta = 0.5;
                (bar, u)
            })
            .collect();
        let report = check_states("inconsistent", cases.iter().map(|(e, u)| (e, u.as_slice())));
        assert!(!report.passes(&Bounds::default()), "{report}");
        assert!(report.worst.residual_hand_ad.unwrap() <= 1e-12, "{report}");
        assert!(report.worst.tangent_hand_ad.unwrap() > 1e-2, "{report}");
    }
}
