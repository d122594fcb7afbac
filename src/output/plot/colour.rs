//! Colour maps (sequential, diverging), how a field is to be coloured
//! ([`Colouring`]) and a field mapped onto one.

use super::span;
use crate::output::frame::Field;
use plotters::style::RGBColor;

/// A colour map: colours sampled evenly over `[0, 1]`, linearly
/// interpolated.
pub(super) struct ColourMap(&'static [(u8, u8, u8)]);

impl ColourMap {
    /// The colour at `t` (clamped to `[0, 1]`; NaN: the middle).
    pub(super) fn at(&self, t: f64) -> RGBColor {
        let samples = self.0;
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.5
        };
        let s = t * (samples.len() - 1) as f64;
        let k = (s.floor() as usize).min(samples.len() - 2);
        let f = s - k as f64;
        let (a, b) = (samples[k], samples[k + 1]);
        let mix = |p: u8, q: u8| (f64::from(p) + f * (f64::from(q) - f64::from(p))).round() as u8;
        RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
    }
}

/// Viridis (matplotlib's perceptually uniform map), nine samples.
pub(super) const VIRIDIS: ColourMap = ColourMap(&[
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
]);

/// Light grey to black (ColorBrewer Greys, its light end cut).
pub(super) const GREYS: ColourMap = ColourMap(&[
    (200, 200, 200),
    (150, 150, 150),
    (99, 99, 99),
    (37, 37, 37),
    (0, 0, 0),
]);

/// Blue – white – red (ColorBrewer RdBu reversed, its darkest ends cut):
/// negative blue, zero white, positive red.
pub(super) const DIVERGING: ColourMap = ColourMap(&[
    (33, 102, 172),
    (67, 147, 195),
    (146, 197, 222),
    (209, 229, 240),
    (247, 247, 247),
    (253, 219, 199),
    (244, 165, 130),
    (214, 96, 77),
    (178, 24, 43),
]);

/// The fill of the cells left out of the colour scale (e.g. ablated):
/// a neutral grey, neither end of any map.
pub(super) const EXCLUDED_FILL: RGBColor = RGBColor(205, 205, 205);

/// How a field colours the elements of a tissue picture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Colouring<'a> {
    /// The field (of the cells, the nodal bars or the vertex bars).
    pub field: &'a str,
    /// The colour bar's title, with its unit (e.g. `"tension (E/ℓ)"`).
    pub label: &'a str,
    /// A signed quantity: a diverging map, white at 0, over a range
    /// symmetric about 0 (else a sequential map over the values' range).
    pub centred: bool,
    /// The colour bar's limits `(lo, hi)`, `lo < hi` (values beyond them
    /// take the end colours); `None`: the values' own range
    /// ([`colour_range`]). A centred colouring keeps 0 white under
    /// asymmetric limits `lo < 0 < hi`: each side scaled on its own.
    pub limits: Option<(f64, f64)>,
}

impl<'a> Colouring<'a> {
    /// `field` on a sequential map, its colour bar titled `label`.
    pub fn new(field: &'a str, label: &'a str) -> Self {
        Self {
            field,
            label,
            centred: false,
            limits: None,
        }
    }

    /// `field` on a diverging map centred on 0.
    pub fn centred(field: &'a str, label: &'a str) -> Self {
        Self {
            centred: true,
            ..Self::new(field, label)
        }
    }

    /// The colouring with its colour bar fixed to `[lo, hi]`.
    pub fn within(self, lo: f64, hi: f64) -> Self {
        Self {
            limits: Some((lo, hi)),
            ..self
        }
    }
}

/// The colour range of `values` as a picture shows them: over the finite
/// values whose flag in `excluded` (same length; e.g. `ablated`) is 0 —
/// excluded elements set no limit — and, when `centred`, symmetric about
/// 0 (`±max|v|`). `None` when no value counts; an error when the range
/// overflows.
pub fn colour_range(
    values: &[f64],
    excluded: Option<&[f64]>,
    centred: bool,
) -> Result<Option<(f64, f64)>, String> {
    let kept = values
        .iter()
        .enumerate()
        .filter(|(k, _)| excluded.is_none_or(|e| e.get(*k).is_none_or(|&f| f == 0.0)))
        .map(|(_, &v)| v)
        .filter(|v| v.is_finite());
    let range = span(kept)?;
    Ok(range.map(|(lo, hi)| {
        if centred {
            let m = lo.abs().max(hi.abs());
            (-m, m)
        } else {
            (lo, hi)
        }
    }))
}

/// A field mapped to colours.
pub(super) struct ColourScale<'a> {
    pub(super) label: &'a str,
    pub(super) values: &'a [f64],
    /// Elements left out of the scale (flag ≠ 0): filled [`EXCLUDED_FILL`].
    pub(super) excluded: Option<&'a [f64]>,
    pub(super) lo: f64,
    pub(super) hi: f64,
    /// A diverging map with 0 at its centre.
    pub(super) centred: bool,
    pub(super) map: &'static ColourMap,
}

impl<'a> ColourScale<'a> {
    /// The scale of `field` as `how` says (`sequential` when not centred),
    /// the elements flagged in `excluded` left out of its range.
    pub(super) fn new(
        field: &'a Field,
        how: Colouring<'a>,
        sequential: &'static ColourMap,
        excluded: Option<&'a [f64]>,
    ) -> Result<Self, String> {
        let (lo, hi) = match how.limits {
            Some((lo, hi)) if lo.is_finite() && hi.is_finite() && lo < hi => (lo, hi),
            Some((lo, hi)) => {
                return Err(format!(
                    "the colour limits {lo}:{hi} are not two finite numbers, the first below the second"
                ));
            }
            None => colour_range(&field.values, excluded, how.centred)?.unwrap_or((0.0, 0.0)),
        };
        Ok(Self {
            label: how.label,
            values: &field.values,
            excluded,
            lo,
            hi,
            centred: how.centred,
            map: if how.centred { &DIVERGING } else { sequential },
        })
    }

    /// The place of `v` on the map, in `[0, 1]` (the middle for a zero
    /// range). Centred, with `lo < 0 < hi`: 0 at 0.5, each side scaled
    /// by its own limit (the same slope for symmetric limits).
    pub(super) fn place(&self, v: f64) -> f64 {
        if self.hi <= self.lo {
            return 0.5;
        }
        if self.centred && self.lo < 0.0 && self.hi > 0.0 {
            let t = if v >= 0.0 {
                0.5 + 0.5 * v / self.hi
            } else {
                0.5 - 0.5 * v / self.lo
            };
            return t.clamp(0.0, 1.0);
        }
        ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
    }

    /// The colour of `v`: its [`place`](Self::place) on the map.
    pub(super) fn colour(&self, v: f64) -> RGBColor {
        self.map.at(self.place(v))
    }

    /// Whether element `k` is left out of the scale.
    pub(super) fn is_excluded(&self, k: usize) -> bool {
        self.excluded
            .is_some_and(|e| e.get(k).is_some_and(|&f| f != 0.0))
    }

    /// The colour of element `k` ([`EXCLUDED_FILL`] when left out).
    pub(super) fn of(&self, k: usize) -> RGBColor {
        if self.is_excluded(k) {
            EXCLUDED_FILL
        } else {
            self.colour(self.values[k])
        }
    }

    /// The range of the values the scale colours (the excluded left out).
    pub(super) fn own_range(&self) -> Result<Option<(f64, f64)>, String> {
        colour_range(self.values, self.excluded, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_maps_end_and_clamp() {
        assert_eq!(VIRIDIS.at(0.0), RGBColor(68, 1, 84));
        assert_eq!(VIRIDIS.at(1.0), RGBColor(253, 231, 37));
        assert_eq!(VIRIDIS.at(-3.0), VIRIDIS.at(0.0));
        assert_eq!(VIRIDIS.at(f64::NAN), VIRIDIS.at(0.5));
        assert_eq!(DIVERGING.at(0.5), RGBColor(247, 247, 247), "white at 0");
    }

    #[test]
    fn a_centred_scale_is_white_at_zero_and_symmetric() {
        let field = Field::new("a", vec![-0.2, 0.05, 0.6]);
        let s = ColourScale::new(&field, Colouring::centred("a", "a"), &VIRIDIS, None).unwrap();
        assert_eq!((s.lo, s.hi), (-0.6, 0.6));
        assert_eq!(s.colour(0.0), RGBColor(247, 247, 247));
        assert_eq!(s.colour(0.6), RGBColor(178, 24, 43));
        assert_eq!(s.colour(-0.6), RGBColor(33, 102, 172));
        let s = ColourScale::new(&field, Colouring::new("a", "a"), &VIRIDIS, None).unwrap();
        assert_eq!((s.lo, s.hi), (-0.2, 0.6));
    }

    #[test]
    fn excluded_elements_set_no_limit_and_are_grey() {
        let field = Field::new("a", vec![0.1, 5.0, -0.3]);
        let flags = [0.0, 1.0, 0.0];
        let s = ColourScale::new(&field, Colouring::new("a", "a"), &VIRIDIS, Some(&flags)).unwrap();
        assert_eq!((s.lo, s.hi), (-0.3, 0.1), "5.0 is excluded");
        assert_eq!(s.of(1), EXCLUDED_FILL);
        assert_eq!(s.of(0), VIRIDIS.at(1.0));
        assert_eq!(
            colour_range(&[1.0, f64::NAN], None, true),
            Ok(Some((-1.0, 1.0)))
        );
        assert_eq!(colour_range(&[1.0], Some(&[1.0]), false), Ok(None));
    }

    #[test]
    fn asymmetric_limits_of_a_centred_scale_keep_zero_white() {
        let field = Field::new("a", vec![0.0]);
        let how = Colouring::centred("a", "a").within(-1.0, 4.0);
        let s = ColourScale::new(&field, how, &VIRIDIS, None).unwrap();
        assert_eq!(s.colour(0.0), RGBColor(247, 247, 247));
        assert_eq!(s.place(2.0), 0.75);
        assert_eq!(s.place(-0.5), 0.25);
        assert_eq!(s.place(-9.0), 0.0, "clamped");
        let bad = Colouring::new("a", "a").within(3.0, 1.0);
        let e = ColourScale::new(&field, bad, &VIRIDIS, None).err().unwrap();
        assert!(e.contains("3:1"), "{e}");
    }
}
