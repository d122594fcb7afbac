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
}

impl<'a> Colouring<'a> {
    /// `field` on a sequential map, its colour bar titled `label`.
    pub fn new(field: &'a str, label: &'a str) -> Self {
        Self {
            field,
            label,
            centred: false,
        }
    }

    /// `field` on a diverging map centred on 0.
    pub fn centred(field: &'a str, label: &'a str) -> Self {
        Self {
            centred: true,
            ..Self::new(field, label)
        }
    }
}

/// A field mapped to colours.
pub(super) struct ColourScale<'a> {
    pub(super) label: &'a str,
    pub(super) values: &'a [f64],
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) map: &'static ColourMap,
}

impl<'a> ColourScale<'a> {
    /// The scale of `field` as `how` says (`sequential` when not centred).
    pub(super) fn new(
        field: &'a Field,
        how: Colouring<'a>,
        sequential: &'static ColourMap,
    ) -> Result<Self, String> {
        let (lo, hi) = span(field.values.iter().copied())?.unwrap_or((0.0, 0.0));
        let (lo, hi, map) = if how.centred {
            let m = lo.abs().max(hi.abs());
            (-m, m, &DIVERGING)
        } else {
            (lo, hi, sequential)
        };
        Ok(Self {
            label: how.label,
            values: &field.values,
            lo,
            hi,
            map,
        })
    }

    /// The colour of `v`: its place in `[lo, hi]` (the middle for a zero
    /// range).
    pub(super) fn colour(&self, v: f64) -> RGBColor {
        let t = if self.hi > self.lo {
            (v - self.lo) / (self.hi - self.lo)
        } else {
            0.5
        };
        self.map.at(t)
    }

    /// The colour of element `k`.
    pub(super) fn of(&self, k: usize) -> RGBColor {
        self.colour(self.values[k])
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
        let s = ColourScale::new(&field, Colouring::centred("a", "a"), &VIRIDIS).unwrap();
        assert_eq!((s.lo, s.hi), (-0.6, 0.6));
        assert_eq!(s.colour(0.0), RGBColor(247, 247, 247));
        assert_eq!(s.colour(0.6), RGBColor(178, 24, 43));
        assert_eq!(s.colour(-0.6), RGBColor(33, 102, 172));
        let s = ColourScale::new(&field, Colouring::new("a", "a"), &VIRIDIS).unwrap();
        assert_eq!((s.lo, s.hi), (-0.2, 0.6));
    }
}
