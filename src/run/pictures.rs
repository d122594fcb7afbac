//! The pictures of a run: the tissue figure of a frame, the energies over
//! the run, each drawn in every format asked for — and the choices a user
//! makes about them ([`PictureOptions`]: pictured steps, colour limits,
//! screen or paper size, time in minutes), so that a figure can go into a
//! paper as it is.

use crate::output::{self, Canvas, Colouring, Frame, ImageFormats, Mark, TissueFigure};
use std::path::Path;

/// What a user chooses about a run's pictures (`monolayer run
/// --picture-steps, --clim, --style, --minutes-per-unit`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PictureOptions {
    /// Steps pictured besides the scene's own (`tissue_step_NNNNNN.png`),
    /// each in `1..=steps`.
    pub steps: Vec<usize>,
    /// Fixed colour limits, by quantity ([`ColourLimit`]).
    pub limits: Vec<ColourLimit>,
    /// Screen or print size.
    pub style: PictureStyle,
    /// The minutes one time unit `T` of the scene stands for: the series
    /// pictures' time axis in minutes (`None`: in `T`).
    pub minutes_per_unit: Option<f64>,
}

/// The quantities a tissue picture colours, as [`ColourLimit`] names them:
/// `area_change` (cells), `tension` (both bar networks), or one network's
/// `nodal_bars.tension` / `vertex_bars.tension`.
pub const COLOURED_QUANTITIES: [&str; 5] = [
    "area_change",
    "tension",
    "cells.area_change",
    "nodal_bars.tension",
    "vertex_bars.tension",
];

/// Fixed colour limits of one quantity of the tissue pictures
/// (`--clim tension=-1:3`).
#[derive(Clone, Debug, PartialEq)]
pub struct ColourLimit {
    /// One of [`COLOURED_QUANTITIES`].
    pub quantity: String,
    /// The lower limit.
    pub lo: f64,
    /// The upper limit, `> lo`.
    pub hi: f64,
}

impl ColourLimit {
    /// Reads `quantity=lo:hi`: a quantity of [`COLOURED_QUANTITIES`], two
    /// finite numbers with `lo < hi`; an error naming what is wrong.
    pub fn parse(text: &str) -> Result<Self, String> {
        let Some((quantity, range)) = text.split_once('=') else {
            return Err(format!(
                "`{text}`: expected quantity=lo:hi, e.g. tension=-1:3"
            ));
        };
        let quantity = quantity.trim();
        if !COLOURED_QUANTITIES.contains(&quantity) {
            return Err(format!(
                "`{text}`: unknown quantity `{quantity}` (the pictures colour {})",
                COLOURED_QUANTITIES.join(", ")
            ));
        }
        let Some((lo, hi)) = range.split_once(':') else {
            return Err(format!(
                "`{text}`: expected the limits as lo:hi, e.g. {quantity}=-1:3"
            ));
        };
        let number = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("`{text}`: `{}` is not a finite number", s.trim()))
        };
        let (lo, hi) = (number(lo)?, number(hi)?);
        if lo >= hi {
            return Err(format!(
                "`{text}`: the lower limit {lo} is not below the upper limit {hi} (write {quantity}={}:{})",
                hi.min(lo),
                hi.max(lo)
            ));
        }
        Ok(Self {
            quantity: quantity.to_string(),
            lo,
            hi,
        })
    }

    /// Whether it sets the limits of `field` on `network` (`cells`,
    /// `nodal_bars`, `vertex_bars`).
    fn names(&self, network: &str, field: &str) -> bool {
        self.quantity == field || self.quantity == format!("{network}.{field}")
    }
}

/// The size of a run's pictures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PictureStyle {
    /// For the screen: 1200 × 800 pixels, texts sized from them.
    #[default]
    Screen,
    /// A one-column paper figure: 85 mm wide at 300 dpi (1004 pixels;
    /// a tissue 85 mm high, a series 60 mm), texts ≥ 7 pt and lines
    /// ≥ 0.5 pt at that size.
    Paper,
    /// A two-column paper figure: 178 mm wide at 300 dpi (a tissue
    /// 120 mm high, a series 90 mm).
    PaperWide,
}

impl PictureStyle {
    /// Reads `screen`, `paper` (one column) or `paper-wide` (two).
    pub fn parse(text: &str) -> Result<Self, String> {
        match text.trim().to_ascii_lowercase().as_str() {
            "screen" => Ok(Self::Screen),
            "paper" => Ok(Self::Paper),
            "paper-wide" => Ok(Self::PaperWide),
            other => Err(format!(
                "unknown style `{other}`: expected screen, paper (one column, 85 mm at 300 dpi) or paper-wide (two columns, 178 mm)"
            )),
        }
    }

    /// The canvas of a tissue picture (a tissue with its colour bars).
    pub fn tissue(self) -> Canvas {
        match self {
            Self::Screen => output::DEFAULT_PLOT_SIZE.into(),
            Self::Paper => Canvas::print(output::ONE_COLUMN_MM, 85.0, output::PAPER_DPI),
            Self::PaperWide => Canvas::print(output::TWO_COLUMN_MM, 120.0, output::PAPER_DPI),
        }
    }

    /// The canvas of a series picture.
    pub fn series(self) -> Canvas {
        match self {
            Self::Screen => output::DEFAULT_PLOT_SIZE.into(),
            Self::Paper => Canvas::print(output::ONE_COLUMN_MM, 60.0, output::PAPER_DPI),
            Self::PaperWide => Canvas::print(output::TWO_COLUMN_MM, 90.0, output::PAPER_DPI),
        }
    }
}

impl PictureOptions {
    /// An error naming the option when one is out of its range for a
    /// scene of `steps` steps.
    pub fn check(&self, steps: usize) -> Result<(), String> {
        if let Some(&k) = self.steps.iter().find(|&&k| k == 0 || k > steps) {
            return Err(format!(
                "--picture-steps: step {k} is outside the scene's steps 1..={steps}"
            ));
        }
        if let Some(m) = self
            .minutes_per_unit
            .filter(|m| !(m.is_finite() && *m > 0.0))
        {
            return Err(format!(
                "--minutes-per-unit {m}: expected a number of minutes > 0"
            ));
        }
        for l in &self.limits {
            if !(l.lo.is_finite() && l.hi.is_finite() && l.lo < l.hi) {
                return Err(format!(
                    "--clim {}={}:{}: expected two finite numbers, the first below the second",
                    l.quantity, l.lo, l.hi
                ));
            }
        }
        Ok(())
    }

    /// The time axis of a series picture: the factor from the scene's
    /// time to the axis's, and the axis's title (`dt`: the scene's time
    /// step) — in `T`, or in minutes with the conversion stated.
    pub fn time_axis(&self, dt: f64) -> (f64, String) {
        match self.minutes_per_unit {
            Some(m) => (m, format!("time t (min; 1 T = {m} min, Δt = {dt} T)")),
            None => (1.0, format!("time t (T; Δt = {dt})")),
        }
    }

    /// The user's limits of `field` on `network`, the last given winning.
    fn limits_of(&self, network: &str, field: &str) -> Option<(f64, f64)> {
        self.limits
            .iter()
            .rev()
            .find(|l| l.names(network, field))
            .map(|l| (l.lo, l.hi))
    }
}

/// The colour limits of each coloured quantity of a run's tissue
/// pictures: cells, nodal bars, vertex bars (`None`: each picture's own).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FigureLimits {
    /// The cells' area change.
    pub cells: Option<(f64, f64)>,
    /// The nodal bars' tension.
    pub nodal_bars: Option<(f64, f64)>,
    /// The vertex bars' tension.
    pub vertex_bars: Option<(f64, f64)>,
}

/// The cell flag left out of the colour range and greyed: the ablated
/// cells (a wound's area change would set the range alone).
const EXCLUDED: &str = "ablated";

/// The picture of a tissue frame — of what the frame has: cells by area
/// change, each network's bars by tension, all signed quantities on
/// diverging maps centred on 0 (white: unchanged, no tension; blue:
/// shrunk, compressed; red: grown, stretched), ablated cells hatched,
/// grey and outside the colour range, the wound ring outlined. Each
/// quantity's colour range is `limits`' where it has one (a range shared
/// across pictures), the user's fixed one over both.
pub fn tissue_figure<'a>(
    frame: &Frame,
    title: &'a str,
    options: &PictureOptions,
    limits: &FigureLimits,
) -> TissueFigure<'a> {
    let has = |fields: &[output::Field], name: &str| fields.iter().any(|f| f.name == name);
    let with = |c: Colouring<'a>, network: &str, shared: Option<(f64, f64)>| match options
        .limits_of(network, c.field)
        .or(shared)
    {
        Some((lo, hi)) => c.within(lo, hi),
        None => c,
    };
    TissueFigure {
        title,
        cells: has(&frame.cell_fields, "area_change").then(|| {
            with(
                Colouring::centred("area_change", "area change A/A0 − 1"),
                "cells",
                limits.cells,
            )
        }),
        nodal_bars: has(&frame.nodal_bar_fields, "tension").then(|| {
            with(
                Colouring::centred("tension", "nodal-bar tension (E/ℓ)"),
                "nodal_bars",
                limits.nodal_bars,
            )
        }),
        vertex_bars: has(&frame.vertex_bar_fields, "tension").then(|| {
            with(
                Colouring::centred("tension", "vertex-bar tension (E/ℓ)"),
                "vertex_bars",
                limits.vertex_bars,
            )
        }),
        hatched: has(&frame.cell_fields, EXCLUDED).then_some(Mark {
            field: EXCLUDED,
            legend: "ablated cells",
        }),
        excluded: has(&frame.cell_fields, EXCLUDED).then_some(EXCLUDED),
        outlined: has(&frame.vertex_bar_fields, "wound_ring").then_some(Mark {
            field: "wound_ring",
            legend: "wound ring",
        }),
    }
}

/// The colour range of each quantity over all of `frames` (the pictured
/// stages of a run), as [`tissue_figure`] colours them: ablated cells left
/// out, symmetric about 0 — one colour bar per quantity for all the
/// pictures. An error when a range overflows.
pub fn shared_limits(frames: &[&Frame]) -> Result<FigureLimits, String> {
    let union = |a: Option<(f64, f64)>, b: Option<(f64, f64)>| match (a, b) {
        (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
        (a, None) => a,
        (None, b) => b,
    };
    let range = |fields: &[output::Field], name: &str, excluded: Option<&[f64]>| {
        fields
            .iter()
            .find(|f| f.name == name)
            .map_or(Ok(None), |f| {
                output::colour_range(&f.values, excluded, true)
            })
    };
    let mut limits = FigureLimits::default();
    for f in frames {
        let excluded = f
            .cell_fields
            .iter()
            .find(|f| f.name == EXCLUDED)
            .map(|f| f.values.as_slice());
        limits.cells = union(
            limits.cells,
            range(&f.cell_fields, "area_change", excluded)?,
        );
        limits.nodal_bars = union(
            limits.nodal_bars,
            range(&f.nodal_bar_fields, "tension", None)?,
        );
        limits.vertex_bars = union(
            limits.vertex_bars,
            range(&f.vertex_bar_fields, "tension", None)?,
        );
    }
    Ok(limits)
}

/// Draws picture `stem` into `out` in every format of `formats`
/// (`draw` once per file).
pub(super) fn draw_pictures(
    out: &Path,
    stem: &str,
    formats: ImageFormats,
    mut draw: impl FnMut(&Path) -> Result<(), output::OutputError>,
) -> Result<(), output::OutputError> {
    formats
        .files(stem)
        .iter()
        .try_for_each(|file| draw(&out.join(file)))
}

/// Draws picture `stem` of the tissue `frame` ([`tissue_figure`], in the
/// colour ranges `limits`) in every format of `formats`, at the size of
/// `options`' style.
pub(super) fn draw_tissue(
    out: &Path,
    stem: &str,
    (formats, options): (ImageFormats, &PictureOptions),
    frame: &Frame,
    title: &str,
    limits: &FigureLimits,
) -> Result<(), output::OutputError> {
    let figure = tissue_figure(frame, title, options, limits);
    draw_pictures(out, stem, formats, |path| {
        output::plot_tissue(path, frame, &figure, options.style.tissue()).map(|_| ())
    })
}

/// Draws `energies.png` (and the other formats): the energy of each
/// network of `steps` (`(x, energies)`) over `x`, the events marked.
pub(super) fn draw_energies<'s>(
    out: &Path,
    name: &str,
    (formats, canvas): (ImageFormats, Canvas),
    x_label: &str,
    steps: impl Iterator<Item = (f64, &'s crate::tissue::Energies)>,
    events: &[(f64, &str)],
) -> Result<(), output::OutputError> {
    let energies = energy_series(steps);
    draw_pictures(out, "energies", formats, |path| {
        output::plot_series_with_events(
            path,
            &format!("Scene {name}: energy of each network"),
            x_label,
            "energy (E)",
            &energies,
            events,
            canvas,
        )
    })
}

/// The energy of each network over `x`, for a picture: the networks whose
/// energy is not 0 throughout, the hooks' sets after the tissue's.
fn energy_series<'s>(
    steps: impl Iterator<Item = (f64, &'s crate::tissue::Energies)>,
) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (x, e) in steps {
        let tissue = [
            ("nodal bars", e.nodal),
            ("vertex bars", e.vertex),
            ("cell areas", e.area),
            ("ξ-penalties", e.xi),
        ];
        let other = e.other.iter().map(|(name, v)| (name.as_str(), *v));
        for (name, v) in tissue.into_iter().chain(other) {
            match series.iter_mut().find(|s| s.0 == name) {
                Some(s) => s.1.push((x, v)),
                None => series.push((name.to_string(), vec![(x, v)])),
            }
        }
    }
    series.retain(|(_, points)| points.iter().any(|p| p.1 != 0.0));
    series
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_limits_are_read_or_refused_with_their_cause() {
        let l = ColourLimit::parse("tension=-1:3.5").unwrap();
        assert_eq!((l.quantity.as_str(), l.lo, l.hi), ("tension", -1.0, 3.5));
        let e = ColourLimit::parse("tension=3:1").unwrap_err();
        assert!(
            e.contains("lower limit 3 is not below the upper limit 1"),
            "{e}"
        );
        let e = ColourLimit::parse("pressure=0:1").unwrap_err();
        assert!(e.contains("unknown quantity `pressure`"), "{e}");
        assert!(ColourLimit::parse("tension=0:nan").is_err());
        assert!(ColourLimit::parse("tension").is_err());
        assert_eq!(PictureStyle::parse("paper"), Ok(PictureStyle::Paper));
        assert!(PictureStyle::parse("poster").is_err());
        assert_eq!(
            PictureStyle::Paper.tissue().size.0,
            1004,
            "85 mm at 300 dpi"
        );
    }
}
