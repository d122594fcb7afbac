//! Fitting a model's series to a measured one (issue #41 item 2,
//! docs/SENSITIVITY.md "Fitting"): Levenberg–Marquardt on the weighted
//! residuals with the exact Jacobian of the forward sensitivities, the
//! fitted parameters' standard errors and correlations (identifiability),
//! and the outputs of `monolayer fit`.
//!
//! * Residuals `r_i = (y(t_i) − value_i)/σ_i`, `y(t_i)` the model's series
//!   (one value per converged step) interpolated linearly between the two
//!   steps around `t_i`; every `t_i` must lie in the run's span, from its
//!   first step's time to its last.
//! * Jacobian `∂r_i/∂p_j`: the same interpolation of `d(column)/dp_j`
//!   ([`crate::sensitivity`]), exact up to the linear solves' round-off;
//!   no finite difference.
//! * Bounds `lo < p < hi` by a transform, not by clamping: the solver
//!   moves `x = logit(s)`, `s = (φ(p) − φ(lo))/(φ(hi) − φ(lo))`, with
//!   `φ = ln` when `lo > 0` (a positive parameter fitted on a log scale)
//!   and `φ(p) = p` otherwise; the chain rule's `dp/dx` scales the
//!   Jacobian's columns. A fit ending within 10⁻⁶ of a bound (relative to
//!   its range) says so: its standard error then means little.
//! * Levenberg–Marquardt: the `levenberg-marquardt` crate (MINPACK's
//!   `lmder` ported), its default tolerances (`ftol = xtol = 10⁻⁸·…`,
//!   `gtol = 0`), at most 100 (p + 1) evaluations.
//! * Standard errors `√diag(s² (JᵀJ)⁻¹)`, `s² = Σ r_i² / (m − p)`, `J` in
//!   the parameters themselves at the solution; correlations
//!   `C_ij/√(C_ii C_jj)`. Identifiability: the singular values of `J`
//!   with each column scaled by `|p_j|` (relative sensitivities); the
//!   Jacobian is called rank-deficient when the smallest is below 10⁻⁸ of
//!   the largest, and any `|correlation| > 0.99` is flagged.

mod bar;
mod data;
mod output;
mod scene;

pub use bar::{HeldBar, S8_BAR_KEYS};
pub use data::{Data, FitParam, parse_params};
pub use output::write_outputs;
pub use scene::SceneForward;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra_lm::{DMatrix, DVector, Dyn, Owned};

/// The largest `|correlation|` of two parameters a fit calls identifiable.
pub const MAX_CORRELATION: f64 = 0.99;

/// The smallest ratio of the relative Jacobian's singular values a fit
/// calls of full rank.
pub const RANK_RATIO: f64 = 1e-8;

/// Why a fit cannot be done.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The data file.
    #[error("data: {0}")]
    Data(String),
    /// A parameter's key or bounds.
    #[error("parameters: {0}")]
    Bounds(String),
    /// The column.
    #[error("column: {0}")]
    Column(String),
    /// The scene cannot be fitted, or a run at some parameters failed.
    #[error("{0}")]
    Model(String),
    /// Writing an output.
    #[error("{0}")]
    Output(String),
}

/// A model's series and its derivatives, one value per converged step.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// The steps' times, increasing.
    pub times: Vec<f64>,
    /// The column's values.
    pub values: Vec<f64>,
    /// `d(value)/d(p_j)`, `[j][step]`.
    pub derivatives: Vec<Vec<f64>>,
}

/// A model a fit runs: its series at given parameter values, with the
/// exact derivatives.
pub trait Forward {
    /// The value of parameter `key` in the model as it stands (where a
    /// fit without a start begins); an error if the key is not one the
    /// model can fit.
    fn value(&self, key: &str) -> Result<f64, FitError>;

    /// The series at `values` of `keys` (in that order) and its
    /// derivative in each.
    fn curve(&mut self, keys: &[String], values: &[f64]) -> Result<Curve, FitError>;
}

/// One bounded parameter's transform (module docs).
#[derive(Clone, Copy, Debug)]
struct Transform {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Transform {
    fn phi(self, p: f64) -> f64 {
        if self.log { p.ln() } else { p }
    }

    /// `p` and `dp/dx` at `x`.
    fn param(self, x: f64) -> (f64, f64) {
        let s = 1.0 / (1.0 + (-x).exp());
        let (a, b) = (self.phi(self.lo), self.phi(self.hi));
        let ds = s * (1.0 - s);
        if self.log {
            let p = (a + (b - a) * s).exp().clamp(self.lo, self.hi);
            (p, p * (b - a) * ds)
        } else {
            (self.lo + (self.hi - self.lo) * s, (self.hi - self.lo) * ds)
        }
    }

    fn unbounded(self, p: f64) -> f64 {
        let (a, b) = (self.phi(self.lo), self.phi(self.hi));
        let s = (self.phi(p) - a) / (b - a);
        (s / (1.0 - s)).ln()
    }

    /// Whether `p` lies within 10⁻⁶ of the range of a bound.
    fn at_bound(self, p: f64) -> bool {
        let (a, b) = (self.phi(self.lo), self.phi(self.hi));
        let s = (self.phi(p) - a) / (b - a);
        !(1e-6..=1.0 - 1e-6).contains(&s)
    }
}

/// What one evaluation of the model gave.
#[derive(Clone, Debug)]
struct Evaluation {
    x: Vec<f64>,
    params: Vec<f64>,
    /// `r_i`.
    residuals: Vec<f64>,
    /// `∂r_i/∂p_j`, row-major `m × n`.
    jacobian: Vec<f64>,
    /// `dp_j/dx_j`.
    scale: Vec<f64>,
    curve: Curve,
    /// The model at the data's times.
    model: Vec<f64>,
}

/// The linear interpolation of a curve at the data's times: for each, the
/// step before and the weight of the step after.
fn interpolation(times: &[f64], at: &[f64]) -> Result<Vec<(usize, f64)>, FitError> {
    let (Some(&first), Some(&last)) = (times.first(), times.last()) else {
        return Err(FitError::Model("the run has no converged step".into()));
    };
    let slack = 1e-9 * (last - first).abs().max(last.abs());
    at.iter()
        .map(|&t| {
            if t < first - slack || t > last + slack {
                return Err(FitError::Data(format!(
                    "the data's time {t} lies outside the run's span {first} to {last} (its \
                     first step's time to its last): drop the point, or change the scene's \
                     phases (`--set loading.hold_steps=…`)"
                )));
            }
            let k = times.partition_point(|&s| s <= t).clamp(1, times.len()) - 1;
            if k + 1 == times.len() {
                return Ok((k, 0.0));
            }
            let w = ((t - times[k]) / (times[k + 1] - times[k])).clamp(0.0, 1.0);
            Ok((k, w))
        })
        .collect()
}

struct Problem<'a, F> {
    forward: &'a mut F,
    keys: Vec<String>,
    transforms: Vec<Transform>,
    data: &'a Data,
    x: Vec<f64>,
    /// The last evaluations (the solver goes back to the best point).
    recent: Vec<Evaluation>,
    error: Option<FitError>,
    jacobians: std::cell::Cell<usize>,
    evaluations: usize,
}

impl<F: Forward> Problem<'_, F> {
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, FitError> {
        let (params, scale): (Vec<f64>, Vec<f64>) = self
            .transforms
            .iter()
            .zip(x)
            .map(|(t, &x)| t.param(x))
            .unzip();
        self.evaluations += 1;
        let curve = self.forward.curve(&self.keys, &params)?;
        let at = interpolation(&curve.times, &self.data.times)?;
        let (m, n) = (at.len(), params.len());
        let mut residuals = Vec::with_capacity(m);
        let mut model = Vec::with_capacity(m);
        let mut jacobian = vec![0.0; m * n];
        let lerp = |s: &[f64], (k, w): (usize, f64)| {
            if w == 0.0 {
                s[k]
            } else {
                (1.0 - w) * s[k] + w * s[k + 1]
            }
        };
        for (i, &kw) in at.iter().enumerate() {
            let y = lerp(&curve.values, kw);
            let sigma = self.data.sigmas[i];
            model.push(y);
            residuals.push((y - self.data.values[i]) / sigma);
            for j in 0..n {
                jacobian[i * n + j] = lerp(&curve.derivatives[j], kw) / sigma;
            }
        }
        if let Some(bad) = residuals
            .iter()
            .chain(&jacobian)
            .position(|v| !v.is_finite())
        {
            return Err(FitError::Model(format!(
                "the model at {} gave a non-finite residual or derivative (entry {bad}): \
                 narrow the bounds",
                describe(&self.keys, &params)
            )));
        }
        Ok(Evaluation {
            x: x.to_vec(),
            params,
            residuals,
            jacobian,
            scale,
            curve,
            model,
        })
    }

    fn current(&self) -> Option<&Evaluation> {
        self.recent.iter().rev().find(|e| e.x == self.x)
    }
}

fn describe(keys: &[String], values: &[f64]) -> String {
    keys.iter()
        .zip(values)
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl<F: Forward> LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, F> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x = x.iter().copied().collect();
        if self.error.is_some() || self.current().is_some() {
            return;
        }
        let x = self.x.clone();
        match self.evaluate(&x) {
            Ok(e) => {
                self.recent.push(e);
                if self.recent.len() > 3 {
                    self.recent.remove(0);
                }
            }
            Err(e) => self.error = Some(e),
        }
    }

    fn params(&self) -> DVector<f64> {
        DVector::from_vec(self.x.clone())
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        Some(DVector::from_vec(self.current()?.residuals.clone()))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let e = self.current()?;
        self.jacobians.set(self.jacobians.get() + 1);
        let n = e.params.len();
        let m = e.residuals.len();
        Some(DMatrix::from_fn(m, n, |i, j| {
            e.jacobian[i * n + j] * e.scale[j]
        }))
    }
}

/// A fit's result.
#[derive(Clone, Debug)]
pub struct FitResult {
    /// The parameters' keys.
    pub keys: Vec<String>,
    /// Where the fit started.
    pub start: Vec<f64>,
    /// The fitted values.
    pub values: Vec<f64>,
    /// Their standard errors; `None` when `JᵀJ` is singular.
    pub stderr: Option<Vec<f64>>,
    /// Their correlation matrix, `[i][j]`; `None` when `JᵀJ` is singular.
    pub correlation: Option<Vec<Vec<f64>>>,
    /// The singular values of the Jacobian with column `j` scaled by
    /// `|p_j|`, largest first.
    pub singular_values: Vec<f64>,
    /// Whether the smallest is below [`RANK_RATIO`] of the largest.
    pub rank_deficient: bool,
    /// The largest `|correlation|` of two different parameters (0 with
    /// one parameter, 1 when `JᵀJ` is singular).
    pub max_correlation: f64,
    /// Identifiability and bound warnings, each a sentence.
    pub warnings: Vec<String>,
    /// Levenberg–Marquardt's iterations (Jacobians evaluated).
    pub iterations: usize,
    /// Runs of the model (each with its sensitivities).
    pub evaluations: usize,
    /// Why the solver stopped.
    pub termination: String,
    /// `Σ r_i²` at the fit.
    pub rss: f64,
    /// `s² = Σ r_i² / (m − p)`.
    pub s2: f64,
    /// The data fitted.
    pub data: Data,
    /// The model at the data's times, at the fit.
    pub model: Vec<f64>,
    /// The model's whole series at the fit.
    pub curve: Curve,
}

impl FitResult {
    /// Whether every parameter is determined: full rank, no correlation
    /// above [`MAX_CORRELATION`].
    pub fn identifiable(&self) -> bool {
        !self.rank_deficient && self.max_correlation <= MAX_CORRELATION
    }
}

/// Fits `params` of `forward` to `data`: Levenberg–Marquardt from their
/// starts (module docs).
pub fn fit<F: Forward>(
    forward: &mut F,
    params: &[FitParam],
    data: &Data,
) -> Result<FitResult, FitError> {
    if params.is_empty() {
        return Err(FitError::Bounds("no parameter to fit".into()));
    }
    let (m, n) = (data.times.len(), params.len());
    if m <= n {
        return Err(FitError::Data(format!(
            "{m} data point(s) for {n} parameter(s): a fit with standard errors needs more \
             points than parameters"
        )));
    }
    let mut transforms = Vec::with_capacity(n);
    let mut start = Vec::with_capacity(n);
    for (k, p) in params.iter().enumerate() {
        p.check()?;
        if params[..k].iter().any(|q| q.key == p.key) {
            return Err(FitError::Bounds(format!(
                "`{}` is given twice: fit each key once",
                p.key
            )));
        }
        let s = match p.start {
            Some(s) => s,
            None => forward.value(&p.key)?,
        };
        if !(s.is_finite() && p.lo < s && s < p.hi) {
            return Err(FitError::Bounds(format!(
                "`{}` starts at {s}, not strictly inside its bounds {}:{}: widen them or give \
                 a start (key=lo:hi:start)",
                p.key, p.lo, p.hi
            )));
        }
        transforms.push(Transform {
            lo: p.lo,
            hi: p.hi,
            log: p.lo > 0.0,
        });
        start.push(s);
    }
    let x0: Vec<f64> = transforms
        .iter()
        .zip(&start)
        .map(|(t, &s)| t.unbounded(s))
        .collect();
    let mut problem = Problem {
        forward,
        keys: params.iter().map(|p| p.key.clone()).collect(),
        transforms,
        data,
        x: Vec::new(),
        recent: Vec::new(),
        error: None,
        jacobians: std::cell::Cell::new(0),
        evaluations: 0,
    };
    problem.set_params(&DVector::from_vec(x0));
    if let Some(e) = problem.error.take() {
        return Err(e);
    }
    let (mut problem, report) = LevenbergMarquardt::new().minimize(problem);
    if let Some(e) = problem.error.take() {
        return Err(e);
    }
    let x = problem.x.clone();
    problem.set_params(&DVector::from_vec(x));
    if let Some(e) = problem.error.take() {
        return Err(e);
    }
    if !report.termination.was_successful() {
        use levenberg_marquardt::TerminationReason as T;
        if !matches!(report.termination, T::LostPatience) {
            return Err(FitError::Model(format!(
                "Levenberg–Marquardt stopped: {:?}; start nearer, or narrow the bounds",
                report.termination
            )));
        }
    }
    let e = problem
        .current()
        .cloned()
        .expect("evaluated at the solution");
    let mut result = statistics(&problem.keys, &problem.transforms, &e, data);
    result.start = start;
    result.iterations = problem.jacobians.get();
    result.evaluations = problem.evaluations;
    result.termination = format!("{:?}", report.termination);
    if matches!(
        report.termination,
        levenberg_marquardt::TerminationReason::LostPatience
    ) {
        result.warnings.push(format!(
            "Levenberg–Marquardt stopped after {} evaluations without converging: the values \
             are its last iterate",
            result.evaluations
        ));
    }
    Ok(result)
}

/// Standard errors, correlations and the identifiability flags at `e`.
fn statistics(keys: &[String], transforms: &[Transform], e: &Evaluation, data: &Data) -> FitResult {
    let (m, n) = (e.residuals.len(), e.params.len());
    let rss: f64 = e.residuals.iter().map(|r| r * r).sum();
    let s2 = rss / (m - n) as f64;
    let jac = DMatrix::from_fn(m, n, |i, j| e.jacobian[i * n + j]);
    // relative sensitivities: column j × |p_j| (a zero parameter: × 1)
    let d: Vec<f64> = e
        .params
        .iter()
        .map(|p| if *p == 0.0 { 1.0 } else { p.abs() })
        .collect();
    let scaled = DMatrix::from_fn(m, n, |i, j| jac[(i, j)] * d[j]);
    let svd = scaled.svd(false, true);
    let mut singular: Vec<f64> = svd.singular_values.iter().copied().collect();
    singular.sort_by(|a, b| b.total_cmp(a));
    let (smax, smin) = (singular[0], singular[n - 1]);
    let rank_deficient = smin <= RANK_RATIO * smax || !smin.is_finite();
    // (JᵀJ)⁻¹ = D V Σ⁻² Vᵀ D
    let inverse = (smin > 0.0).then(|| {
        let v_t = svd.v_t.as_ref().expect("V asked for");
        let mut c = DMatrix::<f64>::zeros(n, n);
        for (k, &s) in svd.singular_values.iter().enumerate() {
            let row = v_t.row(k);
            for i in 0..n {
                for j in 0..n {
                    c[(i, j)] += row[i] * row[j] / (s * s) * d[i] * d[j];
                }
            }
        }
        c
    });
    let (stderr, correlation) = match &inverse {
        Some(c) => {
            let se: Vec<f64> = (0..n).map(|i| (s2 * c[(i, i)]).sqrt()).collect();
            let corr: Vec<Vec<f64>> = (0..n)
                .map(|i| {
                    (0..n)
                        .map(|j| (c[(i, j)] / (c[(i, i)] * c[(j, j)]).sqrt()).clamp(-1.0, 1.0))
                        .collect()
                })
                .collect();
            (Some(se), Some(corr))
        }
        None => (None, None),
    };
    let max_correlation = match &correlation {
        Some(c) => (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| c[i][j].abs())
            .fold(0.0, f64::max),
        None => 1.0,
    };
    let mut warnings = Vec::new();
    if rank_deficient {
        warnings.push(format!(
            "the Jacobian is rank-deficient (relative singular values {smax:.3e} … {smin:.3e}, \
             ratio {:.1e} < {RANK_RATIO:e}): some combination of the parameters does not \
             change the curve; fix one of them",
            smin / smax
        ));
    }
    if let Some(c) = &correlation {
        for i in 0..n {
            for j in i + 1..n {
                if c[i][j].abs() > MAX_CORRELATION {
                    warnings.push(format!(
                        "`{}` and `{}` are correlated {:+.6} (|ρ| > {MAX_CORRELATION}): the \
                         data do not determine them separately; fix one of them",
                        keys[i], keys[j], c[i][j]
                    ));
                }
            }
        }
    }
    for (k, (t, p)) in transforms.iter().zip(&e.params).enumerate() {
        if t.at_bound(*p) {
            warnings.push(format!(
                "`{}` = {p} ends at a bound ({}:{}): its standard error means little; widen \
                 the bounds",
                keys[k], t.lo, t.hi
            ));
        }
    }
    FitResult {
        keys: keys.to_vec(),
        start: Vec::new(),
        values: e.params.clone(),
        stderr,
        correlation,
        singular_values: singular,
        rank_deficient,
        max_correlation,
        warnings,
        iterations: 0,
        evaluations: 0,
        termination: String::new(),
        rss,
        s2,
        data: data.clone(),
        model: e.model.clone(),
        curve: e.curve.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `y = a e^(−b t)`: a model with exact derivatives.
    struct Exp;

    impl Forward for Exp {
        fn value(&self, _: &str) -> Result<f64, FitError> {
            Ok(1.0)
        }
        fn curve(&mut self, _: &[String], p: &[f64]) -> Result<Curve, FitError> {
            let times: Vec<f64> = (0..=40).map(|k| f64::from(k) * 0.1).collect();
            let e: Vec<f64> = times.iter().map(|t| (-p[1] * t).exp()).collect();
            Ok(Curve {
                values: e.iter().map(|e| p[0] * e).collect(),
                derivatives: vec![
                    e.clone(),
                    e.iter().zip(&times).map(|(e, t)| -p[0] * t * e).collect(),
                ],
                times,
            })
        }
    }

    #[test]
    fn an_exponential_is_recovered_and_its_bounds_kept() {
        // data off the steps' times: interpolated; a coarse grid's
        // interpolation error makes the fit approximate, to 1e-3 here
        let times: Vec<f64> = (1..30).map(|k| f64::from(k) * 0.13).collect();
        let values = times.iter().map(|t| 2.0 * (-0.7 * t).exp()).collect();
        let data = Data::new(times, values, None, "test").unwrap();
        let params = [FitParam::new("a", 0.1, 10.0), FitParam::new("b", -5.0, 5.0)];
        let r = fit(&mut Exp, &params, &data).unwrap();
        assert!((r.values[0] - 2.0).abs() < 2e-3, "{:?}", r.values);
        assert!((r.values[1] - 0.7).abs() < 1e-3, "{:?}", r.values);
        assert!(r.identifiable(), "{:?}", r.warnings);
        let t = Transform {
            lo: 0.5,
            hi: 8.0,
            log: true,
        };
        for p in [0.51, 1.0, 7.9] {
            assert!((t.param(t.unbounded(p)).0 - p).abs() < 1e-12 * p);
        }
        assert!(t.param(60.0).0 <= 8.0 && t.param(-60.0).0 >= 0.5);
        // data beyond the run: an error naming the span
        let late = Data::new(vec![1.0, 5.0, 6.0], vec![1.0; 3], None, "late").unwrap();
        let e = fit(&mut Exp, &params, &late).unwrap_err().to_string();
        assert!(e.contains("outside the run's span 0 to 4"), "{e}");
        let twice = [params[0].clone(), params[0].clone()];
        let e = fit(&mut Exp, &twice, &data).unwrap_err().to_string();
        assert!(e.contains("given twice"), "{e}");
    }
}
