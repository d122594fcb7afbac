//! S8's single element as a model to fit (source Fig. 4.18): a power-law
//! bar held at a fixed length from `t0` on the curve its parameters give,
//! `σ(t) = A t^(−α) + B` (MODEL.md §4), whose stress series `σ = k ε` a
//! fit compares with a measured relaxation.
//!
//! The bar starts at `t0` from the closed form's rest length
//! `L(t0) = l / ((γ t0/α)^(−α) + ε_c + 1)` at the parameters being fitted
//! (`α = 1/(n − 1)`), so at any parameters its series is the power law's
//! curve up to the θ-scheme's error; the curve is then a function of
//! `A = k (γ/α)^(−α)`, `α` and `B = ε_c k` alone, and `k`, `γ`, `ε_c`, `n`
//! together are not identifiable (the source's `k`–`γ` degeneracy).
//!
//! Derivatives: the held bar's state does not move (`u̇ = 0`), so
//! `dσ/dp = (∂k/∂p) ε − k (l/L²) dL/dp`, with `dL_(n+1)/dp` from the
//! element's history sensitivity ([`Element::history_sensitivity`]: the
//! power law's local Newton in dual arithmetic) carried from the closed
//! form's `dL(t0)/dp`, which is written out below.

use super::{Curve, FitError, Forward};
use monolayer_elements::law::PowerLaw;
use monolayer_elements::{Element, NodalBar, Param};

/// The keys of the held bar: its law's `k`, `γ`, `ε_c` and `n`.
pub const S8_BAR_KEYS: [&str; 4] = ["bar.k", "bar.gamma", "bar.eps_c", "bar.n"];

/// A power-law bar held at length `l` from `t0` to `t_end` in `steps`
/// steps of the θ-scheme, started on its closed-form relaxation.
#[derive(Clone, Debug, PartialEq)]
pub struct HeldBar {
    /// `[k, γ, ε_c, n]`: the values of [`S8_BAR_KEYS`].
    pub params: [f64; 4],
    /// The held length.
    pub length: f64,
    /// The start time (> 0: the power law's curve is singular at 0).
    pub t0: f64,
    /// The end time.
    pub t_end: f64,
    /// The steps.
    pub steps: usize,
    /// θ of the θ-scheme.
    pub theta: f64,
}

impl HeldBar {
    /// S8's single element with the source's fit `k = 0.011`, `γ = 1000`,
    /// `ε_c = 0.005`, `n = 6.4` ([`crate::scenes::single_bar::s8_single_bar`]),
    /// held at `l = 1.2` over the source's 20 s (`t0 = 1` to 21) in 640
    /// steps of `θ = ½` — the set-up `single_bar`'s test follows to 10⁻⁵.
    pub fn s8() -> Self {
        let r = crate::scenes::single_bar::s8_single_bar();
        Self {
            params: [r.k, r.gamma(), r.eps_c(), r.exponent()],
            length: 1.2,
            t0: 1.0,
            t_end: 21.0,
            steps: 640,
            theta: 0.5,
        }
    }

    /// The closed form's rest length at `t0` and its derivatives in
    /// `[k, γ, ε_c, n]`.
    fn start(&self, p: [f64; 4]) -> (f64, [f64; 4]) {
        let [_, gamma, eps_c, n] = p;
        let (l, t0) = (self.length, self.t0);
        let alpha = 1.0 / (n - 1.0);
        let base = gamma * t0 / alpha;
        let f = base.powf(-alpha); // (γ t0/α)^(−α)
        let d = f + eps_c + 1.0;
        let rest = l / d;
        let dl_dd = -l / (d * d);
        // df/dγ = −α f/γ; df/dα = f (1 − ln(γ t0/α)); dα/dn = −α²
        let df_dgamma = -alpha * f / gamma;
        let df_dn = f * (1.0 - base.ln()) * -(alpha * alpha);
        (rest, [0.0, dl_dd * df_dgamma, dl_dd, dl_dd * df_dn])
    }
}

fn index(key: &str) -> Result<usize, FitError> {
    S8_BAR_KEYS.iter().position(|k| *k == key).ok_or_else(|| {
        FitError::Bounds(format!(
            "`{key}` is not a parameter of the held bar: fit {}",
            S8_BAR_KEYS.join(", ")
        ))
    })
}

impl Forward for HeldBar {
    fn value(&self, key: &str) -> Result<f64, FitError> {
        Ok(self.params[index(key)?])
    }

    fn curve(&mut self, keys: &[String], values: &[f64]) -> Result<Curve, FitError> {
        let mut p = self.params;
        let which: Vec<usize> = keys.iter().map(|k| index(k)).collect::<Result<_, _>>()?;
        for (&j, &v) in which.iter().zip(values) {
            p[j] = v;
        }
        let [k, gamma, eps_c, n] = p;
        let dt = (self.t_end - self.t0) / self.steps as f64;
        let (rest, d_rest) = self.start(p);
        let law = PowerLaw::new(k, gamma, eps_c, n, self.theta, dt, rest)
            .and_then(|law| law.with_history(rest, self.length))
            .map_err(|e| {
                FitError::Model(format!(
                    "the held bar at k = {k}, γ = {gamma}, ε_c = {eps_c}, n = {n}: {e}"
                ))
            })?;
        let mut bar = NodalBar::new(law);
        let l = self.length;
        let u = [l, 0.0, 0.0, 0.0];
        let still = [0.0; 4];
        // per fitted parameter: the history tangent (dL_n/dp, dl_n/dp)
        let mut history: Vec<[f64; 2]> = which.iter().map(|&j| [d_rest[j], 0.0]).collect();
        let names = ["k", "gamma", "eps_c", "n"];
        let mut curve = Curve {
            times: Vec::with_capacity(self.steps),
            values: Vec::with_capacity(self.steps),
            derivatives: vec![Vec::with_capacity(self.steps); which.len()],
        };
        for step in 1..=self.steps {
            for (h, &j) in history.iter_mut().zip(&which) {
                let param = Param::proportional(names[j], p[j]);
                let mut next = [0.0; 2];
                bar.history_sensitivity(Some(param), &h[..], &u, &still, &mut next)
                    .map_err(|e| FitError::Model(format!("the held bar's sensitivity: {e}")))?;
                *h = next;
            }
            bar.commit(&u);
            let rest = bar.law.rest;
            let strain = l / rest - 1.0;
            curve.times.push(self.t0 + step as f64 * dt);
            curve.values.push(k * strain);
            for (d, (h, &j)) in curve.derivatives.iter_mut().zip(history.iter().zip(&which)) {
                let dk = if j == 0 { strain } else { 0.0 };
                d.push(dk - k * l / (rest * rest) * h[0]);
            }
        }
        Ok(curve)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derivatives against central differences of the whole series
    /// (h = 10⁻⁵ relative; differences' error ~h²).
    #[test]
    fn the_held_bars_derivatives_are_its_differences() {
        let mut bar = HeldBar {
            steps: 80,
            ..HeldBar::s8()
        };
        let keys: Vec<String> = S8_BAR_KEYS.iter().map(|k| k.to_string()).collect();
        let p = bar.params;
        let c = bar.curve(&keys, &p).unwrap();
        let rel = crate::scenes::single_bar::s8_single_bar();
        for (t, s) in c.times.iter().zip(&c.values) {
            assert!((s / rel.stress(*t) - 1.0).abs() < 1e-3, "t = {t}: {s}");
        }
        for j in 0..4 {
            let h = 1e-5 * p[j];
            let at = |x: f64, bar: &mut HeldBar| {
                let mut q = p;
                q[j] = x;
                bar.curve(&keys, &q).unwrap().values
            };
            let (up, down) = (at(p[j] + h, &mut bar), at(p[j] - h, &mut bar));
            let big = c.derivatives[j].iter().fold(0.0_f64, |a, d| a.max(d.abs()));
            for s in 0..c.times.len() {
                let fd = (up[s] - down[s]) / (2.0 * h);
                assert!(
                    (fd - c.derivatives[j][s]).abs() < 1e-6 * big,
                    "{}: step {s}: {} vs {fd}",
                    keys[j],
                    c.derivatives[j][s]
                );
            }
        }
    }
}
