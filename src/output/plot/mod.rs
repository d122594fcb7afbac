//! Pictures: time series as lines with their events marked, a frame as a
//! tissue whose cells and bars are coloured by fields of their own.
//!
//! Rendering uses plotters' bitmap (PNG) or SVG backend — chosen by the
//! file's extension — with the DejaVu Sans font embedded in the binary, so
//! no system font library is needed.

mod colour;
mod series;
mod tissue;

pub use colour::{Colouring, colour_range};
pub use series::{plot_series, plot_series_with_events};
pub use tissue::{Mark, TissueFigure, TissueView, plot_frame, plot_tissue};

use super::{OutputError, io_error};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;
use std::error::Error;
use std::path::Path;
use std::sync::OnceLock;

/// The default picture size in pixels (width, height).
pub const DEFAULT_PLOT_SIZE: (u32, u32) = (1200, 800);

/// The print resolution of paper figures (dots per inch).
pub const PAPER_DPI: f64 = 300.0;

/// The width of a one-column figure (mm), as most journals set it.
pub const ONE_COLUMN_MM: f64 = 85.0;

/// The width of a two-column figure (mm).
pub const TWO_COLUMN_MM: f64 = 178.0;

/// A picture's size in pixels, and the resolution it is printed at: a
/// picture for the screen (`dpi: None`) sizes its texts from its pixels,
/// one for print in points (texts ≥ 7 pt, lines ≥ 0.5 pt at `dpi`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Canvas {
    /// Width and height (pixels).
    pub size: (u32, u32),
    /// The print resolution (dots per inch), `None`: for the screen.
    pub dpi: Option<f64>,
}

impl From<(u32, u32)> for Canvas {
    fn from(size: (u32, u32)) -> Self {
        Self { size, dpi: None }
    }
}

impl Canvas {
    /// A picture printed `width_mm` × `height_mm` at `dpi`.
    pub fn print(width_mm: f64, height_mm: f64, dpi: f64) -> Self {
        let px = |mm: f64| (mm / 25.4 * dpi).round() as u32;
        Self {
            size: (px(width_mm), px(height_mm)),
            dpi: Some(dpi),
        }
    }

    /// The size (em) of tick labels and legends at print size (points;
    /// `None` for the screen).
    pub fn label_points(&self) -> Option<f64> {
        let l = Layout::of(*self);
        self.dpi.map(|dpi| l.label / EM * 72.0 / dpi)
    }

    /// The thinnest line drawn (pixels).
    pub fn thinnest_line(&self) -> u32 {
        Layout::of(*self).line
    }
}

/// Plotters draws a font of size `s` (pixels) with an em of `s / 1.24`:
/// a text of `p` points is a font of size `1.24 p` points.
const EM: f64 = 1.24;

/// Smallest and largest accepted width or height, in pixels.
const SIZE_LIMITS: (u32, u32) = (64, 16384);

/// The font family every text uses (registered from the embedded font).
pub(crate) const FONT: &str = "sans-serif";

pub(crate) type DrawResult = Result<(), Box<dyn Error>>;

/// Something drawn on a drawing area of any backend.
pub(crate) trait Scene {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, l: Layout) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Creates the file at `path`, draws `scene` on the backend its extension
/// names, and writes it; a file left half-written by an error is removed.
pub(crate) fn render(path: &Path, canvas: Canvas, scene: &impl Scene) -> Result<(), OutputError> {
    let size = canvas.size;
    let invalid = |what: String| OutputError::Invalid {
        path: path.to_path_buf(),
        what,
    };
    let (lo, hi) = SIZE_LIMITS;
    if let Some(dpi) = canvas
        .dpi
        .filter(|d| !(d.is_finite() && (36.0..=2400.0).contains(d)))
    {
        return Err(invalid(format!(
            "print resolution {dpi} dpi is outside 36..=2400"
        )));
    }
    if !(lo..=hi).contains(&size.0) || !(lo..=hi).contains(&size.1) {
        return Err(invalid(format!(
            "picture size {}×{} is outside {lo}..={hi} pixels",
            size.0, size.1
        )));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let svg = match ext.as_deref() {
        Some("png") => false,
        Some("svg") => true,
        _ => {
            return Err(invalid(
                "a picture's file name must end in .png or .svg".into(),
            ));
        }
    };
    fonts().as_ref().map_err(|message| OutputError::Plot {
        path: path.to_path_buf(),
        message: message.clone(),
    })?;
    let layout = Layout::of(canvas);
    // drawn under a temporary name and renamed into place: a killed run
    // never leaves half a picture
    super::write_atomically(path, |tmp| {
        // Create the file here, so that a missing folder or a permission
        // is an I/O error naming the path; the backend then overwrites it.
        std::fs::File::create(tmp).map_err(|e| io_error(path, e))?;
        let drawn = if svg {
            let root = SVGBackend::new(tmp, size).into_drawing_area();
            scene.draw(&root, layout).and_then(|()| Ok(root.present()?))
        } else {
            let root = BitMapBackend::new(tmp, size).into_drawing_area();
            scene.draw(&root, layout).and_then(|()| Ok(root.present()?))
        };
        drawn.map_err(|e| OutputError::Plot {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    })
}

/// Registers the embedded fonts once.
fn fonts() -> &'static Result<(), String> {
    static FONTS: OnceLock<Result<(), String>> = OnceLock::new();
    FONTS.get_or_init(|| {
        let bad = |_| "the embedded DejaVu font could not be loaded".to_string();
        register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).map_err(bad)?;
        register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).map_err(bad)
    })
}

/// Sizes of texts, margins and the thinnest line (pixels): from the
/// picture's size on the screen, in points for print.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Layout {
    pub(crate) title: f64,
    pub(crate) label: f64,
    pub(crate) desc: f64,
    pub(crate) margin: u32,
    /// The thinnest line (pixels): 1 on the screen, 0.5 pt in print.
    pub(crate) line: u32,
}

impl Layout {
    pub(crate) fn of(canvas: Canvas) -> Self {
        let dim = canvas.size;
        match canvas.dpi {
            // print: 8.5 pt titles, 7 pt ticks and legends, 7.5 pt axis
            // titles (ems), 1.5 mm margins
            Some(dpi) => {
                let pt = dpi / 72.0;
                Layout {
                    title: 8.5 * EM * pt,
                    label: 7.0 * EM * pt,
                    desc: 7.5 * EM * pt,
                    margin: (1.5 / 25.4 * dpi).round() as u32,
                    line: (0.5 * pt).round().max(1.0) as u32,
                }
            }
            None => {
                let s = f64::from(dim.0.min(dim.1));
                Layout {
                    title: (s / 24.0).clamp(14.0, 56.0),
                    label: (s / 42.0).clamp(11.0, 32.0),
                    desc: (s / 34.0).clamp(12.0, 40.0),
                    margin: (s / 40.0).clamp(4.0, 40.0) as u32,
                    line: 1,
                }
            }
        }
    }
}

/// `(min, max)` of finite values, `None` if there are none; an error if
/// the range itself overflows.
pub(crate) fn span(values: impl Iterator<Item = f64>) -> Result<Option<(f64, f64)>, String> {
    let mut r: Option<(f64, f64)> = None;
    for v in values {
        r = Some(r.map_or((v, v), |(a, b)| (a.min(v), b.max(v))));
    }
    match r {
        Some((a, b)) if !(b - a).is_finite() => {
            Err(format!("the data range {a}..{b} is too wide to draw"))
        }
        r => Ok(r),
    }
}

/// `[a, b]` with a margin of `fraction` of its width on each side; a zero
/// width is widened around the value (by 5 % of it, or by 1 at 0).
pub(crate) fn widen(a: f64, b: f64, fraction: f64) -> (f64, f64) {
    let w = b - a;
    let tiny = f64::EPSILON * 64.0 * a.abs().max(b.abs());
    if w <= tiny {
        let m = 0.5 * (a + b);
        let pad = if m == 0.0 { 1.0 } else { 0.05 * m.abs() };
        (m - pad, m + pad)
    } else {
        (a - fraction * w, b + fraction * w)
    }
}

/// Tick labels for an axis over `[lo, hi]`: as many decimals as the tick
/// spacing needs, scientific notation for very large or small numbers.
pub(crate) fn tick_format(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let step = (hi - lo) / 8.0;
    let big = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e5).contains(&big);
    let step_exp = step.log10().floor();
    let decimals = (-step_exp).clamp(0.0, 12.0) as usize;
    move |v: &f64| {
        let v = if v.abs() < step * 1e-6 { 0.0 } else { *v };
        if v == 0.0 {
            "0".to_string()
        } else if scientific {
            let digits = (v.abs().log10().floor() - step_exp).clamp(0.0, 6.0) as usize;
            format!("{v:.digits$e}")
        } else {
            format!("{v:.decimals$}")
        }
    }
}

/// A number in at most four significant digits.
pub(crate) fn short(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&v.abs()) {
        format!("{v:.3e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    #[test]
    fn zero_ranges_are_widened() {
        assert_eq!(widen(2.0, 2.0, 0.05), (1.9, 2.1));
        assert_eq!(widen(0.0, 0.0, 0.05), (-1.0, 1.0));
        let (a, b) = widen(0.0, 10.0, 0.05);
        assert_abs_diff_eq!(a, -0.5, epsilon = 1e-12);
        assert_abs_diff_eq!(b, 10.5, epsilon = 1e-12);
    }

    #[test]
    fn ticks_are_short_and_distinct() {
        let f = tick_format(0.0, 1.0);
        assert_eq!(f(&0.5), "0.5");
        let f = tick_format(1.0, 1.000001);
        assert_ne!(f(&1.0000002), f(&1.0000004));
        let f = tick_format(0.0, 3e6);
        assert_eq!(f(&1e6), "1.0e6");
        assert_eq!(short(0.123456), "0.1235");
        assert_eq!(short(2.0), "2");
    }

    #[test]
    fn a_one_column_print_is_85_mm_at_300_dpi_with_7_pt_labels() {
        let c = Canvas::print(ONE_COLUMN_MM, 70.0, PAPER_DPI);
        assert_eq!(c.size, (1004, 827));
        assert_abs_diff_eq!(c.label_points().unwrap(), 7.0, epsilon = 1e-12);
        assert_eq!(c.thinnest_line(), 2, "0.5 pt at 300 dpi");
        assert_eq!(Canvas::from((1200, 800)).label_points(), None);
    }
}
