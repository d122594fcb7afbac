//! What a fit reads: the measured series (`time,value[,sigma]`) and the
//! parameters with their bounds (`key=lo:hi`), each checked with an error
//! naming the line or the key.

use super::FitError;
use std::path::Path;

/// A measured series: times, values and their standard deviations.
#[derive(Clone, Debug, PartialEq)]
pub struct Data {
    /// The times `t_i`, strictly increasing.
    pub times: Vec<f64>,
    /// The values.
    pub values: Vec<f64>,
    /// The standard deviations `σ_i > 0` (1 where the file gives none:
    /// an unweighted fit, whose `s²` then estimates the noise's variance).
    pub sigmas: Vec<f64>,
}

impl Data {
    /// A series of `times`, `values` and optional `sigmas`, checked as a
    /// file is ([`Data::parse`]); `origin` names it in errors.
    pub fn new(
        times: Vec<f64>,
        values: Vec<f64>,
        sigmas: Option<Vec<f64>>,
        origin: &str,
    ) -> Result<Self, FitError> {
        let bad = |why: String| FitError::Data(format!("{origin}: {why}"));
        let sigmas = sigmas.unwrap_or_else(|| vec![1.0; times.len()]);
        if times.len() != values.len() || sigmas.len() != times.len() {
            return Err(bad(format!(
                "{} times, {} values and {} sigmas: give one of each per point",
                times.len(),
                values.len(),
                sigmas.len()
            )));
        }
        if times.is_empty() {
            return Err(bad("no data point: give lines `time,value[,sigma]`".into()));
        }
        for (i, ((&t, &v), &s)) in times.iter().zip(&values).zip(&sigmas).enumerate() {
            if !(t.is_finite() && v.is_finite() && s.is_finite()) {
                return Err(bad(format!(
                    "point {} is ({t}, {v}, σ = {s}): not finite (a NaN or an infinity); \
                     remove or fix it",
                    i + 1
                )));
            }
            if s <= 0.0 {
                return Err(bad(format!(
                    "point {} has σ = {s}: a standard deviation must be > 0",
                    i + 1
                )));
            }
            if i > 0 && t <= times[i - 1] {
                return Err(bad(format!(
                    "point {} at t = {t} is not after the one before (t = {}): sort the \
                     times, each once",
                    i + 1,
                    times[i - 1]
                )));
            }
        }
        Ok(Self {
            times,
            values,
            sigmas,
        })
    }

    /// Parses CSV text: lines `time,value` or `time,value,sigma` (every
    /// line the same), an optional header line of non-numbers, `#`
    /// comments and blank lines skipped.
    pub fn parse(text: &str, origin: &str) -> Result<Self, FitError> {
        let (mut t, mut v, mut s) = (Vec::new(), Vec::new(), Vec::new());
        let mut width = None;
        let mut first = true;
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            let numbers: Result<Vec<f64>, _> = cells.iter().map(|c| c.parse::<f64>()).collect();
            let Ok(numbers) = numbers else {
                if first {
                    first = false;
                    continue; // the header
                }
                return Err(FitError::Data(format!(
                    "{origin}, line {}: `{line}` is not `time,value[,sigma]` in numbers",
                    n + 1
                )));
            };
            first = false;
            if !(2..=3).contains(&numbers.len()) || width.is_some_and(|w| w != numbers.len()) {
                return Err(FitError::Data(format!(
                    "{origin}, line {}: {} numbers; every line must hold `time,value` or every \
                     line `time,value,sigma`",
                    n + 1,
                    numbers.len()
                )));
            }
            width = Some(numbers.len());
            t.push(numbers[0]);
            v.push(numbers[1]);
            if let Some(&sigma) = numbers.get(2) {
                s.push(sigma);
            }
        }
        let sigmas = (width == Some(3)).then_some(s);
        Self::new(t, v, sigmas, origin)
    }

    /// Reads and parses the file at `path`.
    pub fn load(path: &Path) -> Result<Self, FitError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            FitError::Data(format!("cannot read the data file {}: {e}", path.display()))
        })?;
        Self::parse(&text, &path.display().to_string())
    }
}

/// A parameter to fit: a scene key, its bounds and where the fit starts.
#[derive(Clone, Debug, PartialEq)]
pub struct FitParam {
    /// The key (`tissue.nodal[0].gamma`).
    pub key: String,
    /// The lower bound.
    pub lo: f64,
    /// The upper bound (`> lo`).
    pub hi: f64,
    /// The start (strictly inside the bounds); `None`: the scene's value.
    pub start: Option<f64>,
}

impl FitParam {
    /// A parameter `key` in `[lo, hi]` started at the scene's value.
    pub fn new(key: &str, lo: f64, hi: f64) -> Self {
        Self {
            key: key.to_string(),
            lo,
            hi,
            start: None,
        }
    }

    /// The same, started at `start`.
    pub fn starting_at(mut self, start: f64) -> Self {
        self.start = Some(start);
        self
    }

    /// Checks the bounds: finite, `lo < hi`.
    pub fn check(&self) -> Result<(), FitError> {
        if !(self.lo.is_finite() && self.hi.is_finite() && self.lo < self.hi) {
            return Err(FitError::Bounds(format!(
                "`{}`: bounds {}:{} — give finite bounds lo:hi with lo < hi",
                self.key, self.lo, self.hi
            )));
        }
        Ok(())
    }
}

/// Parses `key=lo:hi,key=lo:hi:start,…` (the start optional: the scene's
/// value when absent).
pub fn parse_params(text: &str) -> Result<Vec<FitParam>, FitError> {
    let mut out: Vec<FitParam> = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let bad = |why: &str| {
            FitError::Bounds(format!(
                "`{item}`: {why}; write key=lo:hi or key=lo:hi:start \
                 (tissue.nodal[0].gamma=100:5000)"
            ))
        };
        let (key, range) = item.split_once('=').ok_or_else(|| bad("no `=`"))?;
        let numbers: Vec<&str> = range.split(':').map(str::trim).collect();
        if !(2..=3).contains(&numbers.len()) {
            return Err(bad("expected two or three numbers separated by `:`"));
        }
        let parsed: Result<Vec<f64>, _> = numbers.iter().map(|n| n.parse::<f64>()).collect();
        let parsed = parsed.map_err(|_| bad("a bound is not a number"))?;
        let mut p = FitParam::new(key.trim(), parsed[0], parsed[1]);
        p.start = parsed.get(2).copied();
        p.check()?;
        if out.iter().any(|q| q.key == p.key) {
            return Err(bad("the key is given twice"));
        }
        out.push(p);
    }
    if out.is_empty() {
        return Err(FitError::Bounds(
            "no parameter to fit: give --params 'key=lo:hi,…'".into(),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_and_bounds_are_checked() {
        let d = Data::parse("time,stress\n1,2\n2,3\n", "d.csv").unwrap();
        assert_eq!(d.times, [1.0, 2.0]);
        assert_eq!(d.sigmas, [1.0, 1.0]);
        let d = Data::parse("# c\n1,2,0.5\n2,3,0.25\n", "d.csv").unwrap();
        assert_eq!(d.sigmas, [0.5, 0.25]);
        let e = Data::parse("1,2\n2,NaN\n", "d.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("point 2") && e.contains("not finite"), "{e}");
        let e = Data::parse("1,2\n1,3\n", "d.csv").unwrap_err().to_string();
        assert!(e.contains("not after"), "{e}");
        let e = Data::parse("1,2\n2,3,1\n", "d.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
        let p = parse_params("a.b=1:2, c.d=0:3:1.5").unwrap();
        assert_eq!(p[1].start, Some(1.5));
        for bad in ["a=2:1", "a=1", "a=x:2", "a=0:inf", "a", ""] {
            assert!(parse_params(bad).is_err(), "{bad}");
        }
    }
}
