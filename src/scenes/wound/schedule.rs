//! The wound ring's contractility as a function of time (issue 40, item
//! 4; the source's own suggested next step, §4.4.4, a ring contractility
//! that varies in time).
//!
//! The source multiplies the ring's `ε_c` by 5 at one instant, 12 steps
//! after the ablation. A schedule is the piecewise-linear factor through
//! `[t, factor]` points; the source's step is the schedule
//! `[[0, 1], [T, 1], [T, 5]]` with `T` the end of the last step before the
//! ring phase ([`RingSchedule::step`]), evaluated to the same `1.0` and
//! `5.0` — the built-in scenes run through this code unchanged, bit for
//! bit.

use crate::pipeline::SceneError;

/// A piecewise-linear ring factor `f(t)` through `points` (`[t, f]`, times
/// non-decreasing). Step `s` takes `f(t_s)`, `t_s` the time at its end (as
/// the series' `time` column; the laws are implicit, evaluated at the end
/// of the step). Before the first point `f` is the first factor, after the
/// last the last; two points at one time are a jump, the step ending at
/// that time taking the first factor and later steps the second.
#[derive(Clone, Debug, PartialEq)]
pub struct RingSchedule {
    /// The `[t, factor]` points.
    pub points: Vec<[f64; 2]>,
}

impl RingSchedule {
    /// The source's step: factor 1 up to time `t` (the end of the last step
    /// before the ring phase), `factor` after it.
    pub fn step(t: f64, factor: f64) -> Self {
        RingSchedule {
            points: vec![[0.0, 1.0], [t, 1.0], [t, factor]],
        }
    }

    /// Refuses a schedule no run can follow, naming `wound.ring_schedule`:
    /// no point, a time or factor not finite, a factor ≤ 0, times going
    /// back, three points at one time.
    pub fn validate(&self) -> Result<(), SceneError> {
        let invalid = |why: String| {
            Err(SceneError::Invalid {
                key: "wound.ring_schedule",
                why,
            })
        };
        if self.points.is_empty() {
            return invalid("no point: give [t, factor] points, times non-decreasing".into());
        }
        for (k, &[t, f]) in self.points.iter().enumerate() {
            if !(t.is_finite() && f.is_finite() && f > 0.0) {
                return invalid(format!(
                    "point {k} is [{t}, {f}]: give a finite time and a finite factor > 0"
                ));
            }
        }
        for (k, w) in self.points.windows(2).enumerate() {
            if w[1][0] < w[0][0] {
                return invalid(format!(
                    "point {} is at t = {}, before point {k} at t = {}: list the points in time",
                    k + 1,
                    w[1][0],
                    w[0][0]
                ));
            }
        }
        if let Some(k) = self
            .points
            .windows(3)
            .position(|w| w[0][0] == w[1][0] && w[1][0] == w[2][0])
        {
            return invalid(format!(
                "points {k}, {} and {} are all at t = {}: a jump is two points at one time",
                k + 1,
                k + 2,
                self.points[k][0]
            ));
        }
        Ok(())
    }

    /// The factor at time `t` (see the type's doc; a validated schedule).
    pub fn at(&self, t: f64) -> f64 {
        let p = &self.points;
        let Some(&[t0, f0]) = p.first() else {
            return 1.0;
        };
        if t <= t0 {
            return f0;
        }
        // the first point after t: t lies in (p[i−1].t, p[i].t]
        match p.iter().position(|q| q[0] >= t) {
            None => p[p.len() - 1][1],
            Some(i) => {
                let ([ta, fa], [tb, fb]) = (p[i - 1], p[i]);
                if t == tb {
                    // at a point (of a jump, its first one)
                    fb
                } else {
                    fa + (fb - fa) * ((t - ta) / (tb - ta))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_source_step_is_exact_and_ramps_interpolate() {
        let s = RingSchedule::step(3.1, 5.0);
        assert_eq!(
            (s.at(0.05), s.at(3.1), s.at(3.15), s.at(99.0)),
            (1.0, 1.0, 5.0, 5.0)
        );
        let ramp = RingSchedule {
            points: vec![[1.0, 1.0], [3.0, 5.0]],
        };
        assert_eq!(
            (ramp.at(0.0), ramp.at(1.0), ramp.at(3.0), ramp.at(4.0)),
            (1.0, 1.0, 5.0, 5.0)
        );
        assert!((ramp.at(2.5) - 4.0).abs() < 1e-15);
        let why = |points: Vec<[f64; 2]>| match (RingSchedule { points }).validate() {
            Err(SceneError::Invalid { key, why }) => format!("{key}: {why}"),
            other => panic!("{other:?}"),
        };
        assert!(why(vec![]).starts_with("wound.ring_schedule: no point"));
        assert!(why(vec![[0.0, 1.0], [1.0, 0.0]]).contains("point 1 is [1, 0]"));
        assert!(why(vec![[2.0, 1.0], [1.0, 2.0]]).contains("before point 0"));
        assert!(why(vec![[1.0, 1.0], [1.0, 2.0], [1.0, 3.0]]).contains("all at t = 1"));
    }
}
