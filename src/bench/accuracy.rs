//! Accuracy against time: the S8 single bar (power law, closed-form
//! relaxation) at halving time steps for θ = ½ and θ = 1 — the error a user
//! buys with each step size.

use super::driver::best_of;
use crate::scenes::single_bar::{run_s8_single_bar, s8_single_bar};

/// One time step of the S8 single-bar table.
#[derive(Clone, Copy, Debug)]
pub struct StepRow {
    /// θ of the scheme.
    pub theta: f64,
    /// Steps over the hold.
    pub steps: usize,
    /// Time step (s).
    pub dt: f64,
    /// Largest relative stress error against the closed form over the
    /// samples.
    pub error: f64,
    /// Best wall time of the whole hold (s).
    pub seconds: f64,
}

/// The hold: `l = 1.2` from `t0 = 1 s` to `t_end = 21 s`.
pub const HOLD: (f64, f64, f64) = (1.2, 1.0, 21.0);

/// The S8 single bar at `base · 2^k` steps, `k < levels`, for θ ∈ {½, 1}.
pub fn time_steps(base: usize, levels: usize, repeats: usize) -> Vec<Result<StepRow, String>> {
    let (l, t0, t_end) = HOLD;
    let rel = s8_single_bar();
    let mut out = Vec::new();
    for theta in [0.5, 1.0] {
        for k in 0..levels {
            let steps = base << k;
            let (seconds, series) =
                best_of(repeats, || run_s8_single_bar(theta, l, t0, t_end, steps));
            out.push(series.map_err(|e| e.to_string()).map(|series| {
                let error = series
                    .iter()
                    .map(|(s, exact)| (rel.k * s.strain - exact).abs() / exact)
                    .fold(0.0, f64::max);
                StepRow {
                    theta,
                    steps,
                    dt: (t_end - t0) / steps as f64,
                    error,
                    seconds,
                }
            }));
        }
    }
    out
}

/// Indices of the rows on the Pareto front of (time, error): no other row
/// is both faster and more accurate.
pub fn pareto(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(t, e)| {
            !points
                .iter()
                .any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e))
        })
        .collect()
}
