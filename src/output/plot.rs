//! Pictures: time series as lines with their events marked, a frame as a
//! tissue whose cells and bars are coloured by fields of their own.
//!
//! Rendering uses plotters' bitmap (PNG) or SVG backend — chosen by the
//! file's extension — with the DejaVu Sans font embedded in the binary, so
//! no system font library is needed.

use super::frame::{Field, Frame};
use super::{OutputError, io_error};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::error::Error;
use std::path::Path;
use std::sync::OnceLock;

/// The default picture size in pixels (width, height).
pub const DEFAULT_PLOT_SIZE: (u32, u32) = (1200, 800);

/// Smallest and largest accepted width or height, in pixels.
const SIZE_LIMITS: (u32, u32) = (64, 16384);

/// The font family every text uses (registered from the embedded font).
const FONT: &str = "sans-serif";

type DrawResult = Result<(), Box<dyn Error>>;

/// Line colours of the series (Tableau 10).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Plots `series` — `(label, points)` pairs — as lines over one pair of
/// axes, with a legend (series with an empty label get no entry), at `path`
/// (`.png` or `.svg`) of `size` pixels.
///
/// Axes span the data (the y-axis with a 5 % margin); a zero range is
/// widened around its value, and a plot with no point at all is drawn with
/// unit axes and the note "no data". Series of at most 40 points also get
/// a marker per point, so a single point shows. A non-finite coordinate is
/// an error naming the series and the point.
pub fn plot_series<S: AsRef<str>>(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(S, Vec<(f64, f64)>)],
    size: (u32, u32),
) -> Result<(), OutputError> {
    plot_series_with_events(path, title, x_label, y_label, series, &[], size)
}

/// [`plot_series`] with events: `(x, label)` pairs drawn as dashed
/// vertical lines, each labelled at its top (the x-axis spans them too).
/// A non-finite event is an error naming it.
pub fn plot_series_with_events<S: AsRef<str>>(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(S, Vec<(f64, f64)>)],
    events: &[(f64, &str)],
    size: (u32, u32),
) -> Result<(), OutputError> {
    let path = path.as_ref();
    let invalid = |what: String| OutputError::Invalid {
        path: path.to_path_buf(),
        what,
    };
    for (label, points) in series {
        if let Some((k, p)) = points
            .iter()
            .enumerate()
            .find(|(_, p)| !(p.0.is_finite() && p.1.is_finite()))
        {
            return Err(invalid(format!(
                "series `{}`: point {k} is ({}, {}), not finite",
                label.as_ref(),
                p.0,
                p.1
            )));
        }
    }
    if let Some((x, label)) = events.iter().find(|e| !e.0.is_finite()) {
        return Err(invalid(format!(
            "event `{label}` is at x = {x}, not finite"
        )));
    }
    let all = || series.iter().flat_map(|(_, p)| p.iter());
    let x = span(all().map(|p| p.0).chain(events.iter().map(|e| e.0))).map_err(invalid)?;
    let y = span(all().map(|p| p.1)).map_err(invalid)?;
    let empty = x.is_none();
    let (x0, x1) = x.map_or((0.0, 1.0), |(a, b)| widen(a, b, 0.0));
    let (y0, y1) = y.map_or((0.0, 1.0), |(a, b)| widen(a, b, 0.05));
    let scene = SeriesScene {
        title,
        x_label,
        y_label,
        series: series
            .iter()
            .map(|(l, p)| (l.as_ref(), p.as_slice()))
            .collect(),
        events,
        x: (x0, x1),
        y: (y0, y1),
        empty,
    };
    render(path, size, &scene)
}

/// Draws `frame` as a tissue at `path` (`.png` or `.svg`) of `size`
/// pixels, titled `title`, its cells filled by the cell field `field` on
/// a sequential map with its colour bar (`None`: a plain fill), nodal bars
/// light grey, vertex bars dark — [`plot_tissue`] with only the cells
/// coloured.
pub fn plot_frame(
    path: impl AsRef<Path>,
    frame: &Frame,
    field: Option<&str>,
    title: &str,
    size: (u32, u32),
) -> Result<(), OutputError> {
    let figure = TissueFigure {
        title,
        cells: field.map(|f| Colouring::new(f, f)),
        ..TissueFigure::default()
    };
    plot_tissue(path, frame, &figure, size).map(|_| ())
}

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

/// What a tissue picture shows ([`plot_tissue`]): each network coloured
/// by a field of its own with its own colour bar, or plain; cells of a
/// flag hatched, vertex bars of a flag outlined.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TissueFigure<'a> {
    /// The title above the picture.
    pub title: &'a str,
    /// The cells' fill (`None`: a plain fill).
    pub cells: Option<Colouring<'a>>,
    /// The nodal bars' colour (`None`: light grey).
    pub nodal_bars: Option<Colouring<'a>>,
    /// The vertex bars' colour (`None`: near black).
    pub vertex_bars: Option<Colouring<'a>>,
    /// A cell flag: the cells where it is 1 are hatched (e.g. `ablated`).
    pub hatched: Option<Mark<'a>>,
    /// A vertex-bar flag: the bars where it is 1 are outlined in magenta
    /// under their own colour (e.g. `wound_ring`).
    pub outlined: Option<Mark<'a>>,
}

/// Where a tissue picture put the tissue: data coordinates to pixels of
/// the picture (for annotations, and for tests that look at pixels).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TissueView {
    /// Pixel of the data point `(0, 0)`.
    origin: (f64, f64),
    /// Pixels per data unit (the same in `x` and `y`; `y` points down on
    /// the picture).
    scale: f64,
}

impl TissueView {
    /// The pixel `(column, row)` of the data point `(x, y)`.
    pub fn pixel(&self, x: f64, y: f64) -> (i32, i32) {
        (
            (self.origin.0 + self.scale * x).round() as i32,
            (self.origin.1 - self.scale * y).round() as i32,
        )
    }

    /// Pixels per data unit.
    pub fn scale(&self) -> f64 {
        self.scale
    }
}

/// A flag field of a tissue picture and what its legend says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mark<'a> {
    /// The flag (0/1) field.
    pub field: &'a str,
    /// Its legend entry (e.g. `"ablated cells"`).
    pub legend: &'a str,
}

/// Draws `frame` as a tissue at `path` (`.png` or `.svg`) of `size`
/// pixels as `figure` says: the tissue at equal scales with a scale bar
/// (no axes), the colour bar of each coloured network beside it, the
/// legend of the marks under the title. Returns where the tissue is on the
/// picture.
///
/// The frame is validated first ([`Frame::validate`]); a field the frame
/// does not have is an error naming those it has.
pub fn plot_tissue<'a>(
    path: impl AsRef<Path>,
    frame: &'a Frame,
    figure: &TissueFigure<'a>,
    size: (u32, u32),
) -> Result<TissueView, OutputError> {
    let path = path.as_ref();
    frame.validate().map_err(|source| OutputError::Frame {
        path: path.to_path_buf(),
        source,
    })?;
    let cells = colour_scale(path, &frame.cell_fields, figure.cells, "cells", &VIRIDIS)?;
    let nodal = colour_scale(
        path,
        &frame.nodal_bar_fields,
        figure.nodal_bars,
        "nodal bars",
        &GREYS,
    )?;
    let vertex = colour_scale(
        path,
        &frame.vertex_bar_fields,
        figure.vertex_bars,
        "vertex bars",
        &VIRIDIS,
    )?;
    let flags = |fields: &'a [Field], mark: Option<Mark<'a>>, elements| {
        mark.map(|m| find_field(path, fields, m.field, elements).map(|f| (m, f.values.as_slice())))
            .transpose()
    };
    let hatched = flags(&frame.cell_fields, figure.hatched, "cells")?;
    let outlined = flags(&frame.vertex_bar_fields, figure.outlined, "vertex bars")?;
    let scene = FrameScene {
        frame,
        title: figure.title,
        cells,
        nodal,
        vertex,
        hatched,
        outlined,
        view: std::cell::Cell::new(None),
    };
    render(path, size, &scene)?;
    Ok(scene.view.get().unwrap_or(TissueView {
        origin: (0.0, 0.0),
        scale: 1.0,
    }))
}

/// Something drawn on a drawing area of any backend.
trait Scene {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Creates the file at `path`, draws `scene` on the backend its extension
/// names, and writes it; a file left half-written by an error is removed.
fn render(path: &Path, size: (u32, u32), scene: &impl Scene) -> Result<(), OutputError> {
    let invalid = |what: String| OutputError::Invalid {
        path: path.to_path_buf(),
        what,
    };
    let (lo, hi) = SIZE_LIMITS;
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
    // drawn under a temporary name and renamed into place: a killed run
    // never leaves half a picture
    super::run_dir::write_atomically(path, |tmp| {
        // Create the file here, so that a missing folder or a permission
        // is an I/O error naming the path; the backend then overwrites it.
        std::fs::File::create(tmp).map_err(|e| io_error(path, e))?;
        let drawn = if svg {
            let root = SVGBackend::new(tmp, size).into_drawing_area();
            scene.draw(&root).and_then(|()| Ok(root.present()?))
        } else {
            let root = BitMapBackend::new(tmp, size).into_drawing_area();
            scene.draw(&root).and_then(|()| Ok(root.present()?))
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

/// Sizes of texts and margins, from the picture's size.
#[derive(Clone, Copy)]
struct Layout {
    title: f64,
    label: f64,
    desc: f64,
    margin: u32,
}

impl Layout {
    fn of(dim: (u32, u32)) -> Self {
        let s = f64::from(dim.0.min(dim.1));
        Layout {
            title: (s / 24.0).clamp(14.0, 56.0),
            label: (s / 42.0).clamp(11.0, 32.0),
            desc: (s / 34.0).clamp(12.0, 40.0),
            margin: (s / 40.0).clamp(4.0, 40.0) as u32,
        }
    }
}

/// `(min, max)` of finite values, `None` if there are none; an error if
/// the range itself overflows.
fn span(values: impl Iterator<Item = f64>) -> Result<Option<(f64, f64)>, String> {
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
fn widen(a: f64, b: f64, fraction: f64) -> (f64, f64) {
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
fn tick_format(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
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

struct SeriesScene<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    series: Vec<(&'a str, &'a [(f64, f64)])>,
    events: &'a [(f64, &'a str)],
    x: (f64, f64),
    y: (f64, f64),
    empty: bool,
}

impl Scene for SeriesScene<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let l = Layout::of(root.dim_in_pixel());
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(
                self.title,
                (FONT, l.title).into_font().style(FontStyle::Bold),
            )
            .margin(l.margin)
            .margin_right(2 * l.margin)
            .x_label_area_size((l.label * 2.0 + l.desc * 1.6) as u32)
            .y_label_area_size((l.label * 4.2 + l.desc * 1.4) as u32)
            .build_cartesian_2d(self.x.0..self.x.1, self.y.0..self.y.1)?;
        let fx = tick_format(self.x.0, self.x.1);
        let fy = tick_format(self.y.0, self.y.1);
        chart
            .configure_mesh()
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .label_style((FONT, l.label))
            .axis_desc_style((FONT, l.desc))
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .bold_line_style(RGBColor(200, 200, 200).stroke_width(1))
            .light_line_style(RGBColor(238, 238, 238).stroke_width(1))
            .axis_style(BLACK.stroke_width(1))
            .draw()?;
        let width = (l.label / 7.0).clamp(1.0, 4.0) as u32;
        let event = RGBColor(110, 110, 110);
        for &(x, label) in self.events {
            chart.draw_series(DashedLineSeries::new(
                [(x, self.y.0), (x, self.y.1)],
                (l.label * 0.6) as i32,
                (l.label * 0.4) as i32,
                event.stroke_width(width.max(2) - 1),
            ))?;
            let (px, py) = chart.backend_coord(&(x, self.y.1));
            root.draw(&Text::new(
                label,
                (px + (l.label * 0.3) as i32, py + (l.label * 0.9) as i32),
                TextStyle::from((FONT, l.label).into_font())
                    .color(&event)
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            ))?;
        }
        let mut labelled = false;
        for (k, &(label, points)) in self.series.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let style = colour.stroke_width(width);
            let drawn = chart.draw_series(LineSeries::new(points.iter().copied(), style))?;
            if !label.is_empty() {
                labelled = true;
                let len = (l.label * 2.0) as i32;
                drawn
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + len, y)], style));
            }
            if points.len() <= 40 {
                let r = 1.5 * f64::from(width) + 1.0;
                chart.draw_series(
                    points
                        .iter()
                        .map(|&p| Circle::new(p, r as i32, colour.filled())),
                )?;
            }
        }
        if labelled {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .margin(l.margin / 2)
                .legend_area_size((l.label * 2.0) as u32 + l.margin / 2)
                .label_font((FONT, l.label))
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(120, 120, 120))
                .draw()?;
        }
        if self.empty {
            let area = chart.plotting_area();
            let (w, h) = area.dim_in_pixel();
            let style = TextStyle::from((FONT, l.desc).into_font())
                .color(&RGBColor(120, 120, 120))
                .pos(Pos::new(HPos::Center, VPos::Center));
            area.strip_coord_spec().draw(&Text::new(
                "no data",
                ((w / 2) as i32, (h / 2) as i32),
                style,
            ))?;
        }
        Ok(())
    }
}

/// The field `name` of `fields` (on `elements`), or the error naming those
/// there are.
fn find_field<'a>(
    path: &Path,
    fields: &'a [Field],
    name: &str,
    elements: &'static str,
) -> Result<&'a Field, OutputError> {
    fields
        .iter()
        .find(|f| f.name == name)
        .ok_or_else(|| OutputError::UnknownField {
            path: path.to_path_buf(),
            field: name.to_string(),
            elements,
            available: fields.iter().map(|f| f.name.clone()).collect(),
        })
}

/// The colour scale of `how` over `fields` (`None` when not coloured).
fn colour_scale<'a>(
    path: &Path,
    fields: &'a [Field],
    how: Option<Colouring<'a>>,
    elements: &'static str,
    sequential: &'static ColourMap,
) -> Result<Option<ColourScale<'a>>, OutputError> {
    let Some(how) = how else {
        return Ok(None);
    };
    let field = find_field(path, fields, how.field, elements)?;
    ColourScale::new(field, how, sequential)
        .map(Some)
        .map_err(|what| OutputError::Invalid {
            path: path.to_path_buf(),
            what: format!("field `{}`: {what}", how.field),
        })
}

/// A colour map: colours sampled evenly over `[0, 1]`, linearly
/// interpolated.
struct ColourMap(&'static [(u8, u8, u8)]);

impl ColourMap {
    /// The colour at `t` (clamped to `[0, 1]`; NaN: the middle).
    fn at(&self, t: f64) -> RGBColor {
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
const VIRIDIS: ColourMap = ColourMap(&[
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
const GREYS: ColourMap = ColourMap(&[
    (200, 200, 200),
    (150, 150, 150),
    (99, 99, 99),
    (37, 37, 37),
    (0, 0, 0),
]);

/// Blue – white – red (ColorBrewer RdBu reversed, its darkest ends cut):
/// negative blue, zero white, positive red.
const DIVERGING: ColourMap = ColourMap(&[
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

/// A field mapped to colours.
struct ColourScale<'a> {
    label: &'a str,
    values: &'a [f64],
    lo: f64,
    hi: f64,
    map: &'static ColourMap,
}

impl<'a> ColourScale<'a> {
    /// The scale of `field` as `how` says (`sequential` when not centred).
    fn new(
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
    fn colour(&self, v: f64) -> RGBColor {
        let t = if self.hi > self.lo {
            (v - self.lo) / (self.hi - self.lo)
        } else {
            0.5
        };
        self.map.at(t)
    }

    /// The colour of element `k`.
    fn of(&self, k: usize) -> RGBColor {
        self.colour(self.values[k])
    }
}

struct FrameScene<'a> {
    frame: &'a Frame,
    title: &'a str,
    cells: Option<ColourScale<'a>>,
    nodal: Option<ColourScale<'a>>,
    vertex: Option<ColourScale<'a>>,
    hatched: Option<(Mark<'a>, &'a [f64])>,
    outlined: Option<(Mark<'a>, &'a [f64])>,
    /// Where the tissue was drawn (set by `draw`).
    view: std::cell::Cell<Option<TissueView>>,
}

/// The fill of cells when no field is plotted.
const PLAIN_FILL: RGBColor = RGBColor(222, 226, 206);
/// Vertex bars, uncoloured.
const VERTEX_BAR: RGBColor = RGBColor(25, 25, 25);
/// Nodal bars, uncoloured.
const NODAL_BAR: RGBColor = RGBColor(175, 175, 175);
/// Nodes.
const NODE: RGBColor = RGBColor(200, 30, 30);
/// The hatching of marked cells.
const HATCH: RGBColor = RGBColor(60, 60, 60);
/// The outline of marked vertex bars.
const OUTLINE: RGBColor = RGBColor(255, 0, 255);

impl Scene for FrameScene<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let l = Layout::of(root.dim_in_pixel());
        root.fill(&WHITE)?;
        let marks: Vec<(bool, &str)> = [
            self.hatched.map(|(m, _)| (true, m.legend)),
            self.outlined.map(|(m, _)| (false, m.legend)),
        ]
        .into_iter()
        .flatten()
        .collect();
        let band = (l.title * if marks.is_empty() { 2.0 } else { 3.1 }) as u32;
        let (top, body) = root.split_vertically(band);
        let (w, _) = top.dim_in_pixel();
        let title_y = (l.title * 1.0) as i32;
        top.draw(&Text::new(
            self.title,
            ((w / 2) as i32, title_y),
            TextStyle::from((FONT, l.title).into_font().style(FontStyle::Bold))
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
        if !marks.is_empty() {
            draw_legend(&top, &marks, (l.title * 2.3) as i32, l)?;
        }
        let scales: Vec<&ColourScale<'_>> = [&self.cells, &self.nodal, &self.vertex]
            .into_iter()
            .flatten()
            .collect();
        let (w, _) = body.dim_in_pixel();
        let bar_w = ((l.label * 8.5) as u32).clamp(40, w / 6);
        let bars_w = bar_w * scales.len() as u32;
        let (tissue, mut bars) = body.split_horizontally(w - bars_w);
        self.draw_tissue(&tissue, l)?;
        for scale in scales {
            let (bar, rest) = bars.split_horizontally(bar_w);
            draw_colour_bar(&bar, scale, l)?;
            bars = rest;
        }
        Ok(())
    }
}

/// The legend of the marks, centred on row `y` of `area`: a hatched
/// square or a magenta line, then its text.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    marks: &[(bool, &str)],
    y: i32,
    l: Layout,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let font = (FONT, l.label).into_font();
    let swatch = (l.label * 1.2) as i32;
    let gap = (l.label * 1.5) as i32;
    let widths: Vec<i32> = marks
        .iter()
        .map(|(_, text)| {
            area.estimate_text_size(text, &TextStyle::from(font.clone()))
                .map(|(w, _)| w as i32)
                .unwrap_or(0)
        })
        .collect();
    let total: i32 =
        widths.iter().map(|w| swatch + gap / 3 + w).sum::<i32>() + gap * (marks.len() as i32 - 1);
    let (w, _) = area.dim_in_pixel();
    let mut x = (w as i32 - total) / 2;
    for (&(hatch, text), width) in marks.iter().zip(widths) {
        let (x0, y0, x1, y1) = (x, y - swatch / 2, x + swatch, y + swatch / 2);
        if hatch {
            area.draw(&Rectangle::new([(x0, y0), (x1, y1)], WHITE.filled()))?;
            let square = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
            for segment in hatching(&square.map(|(a, b)| (f64::from(a), f64::from(b))), 5.0) {
                area.draw(&PathElement::new(segment.to_vec(), HATCH.stroke_width(1)))?;
            }
            area.draw(&Rectangle::new([(x0, y0), (x1, y1)], HATCH.stroke_width(1)))?;
        } else {
            area.draw(&PathElement::new(
                vec![(x0, y), (x1, y)],
                OUTLINE.stroke_width((l.label / 4.0).max(3.0) as u32),
            ))?;
        }
        area.draw(&Text::new(
            text,
            (x1 + gap / 3, y),
            TextStyle::from(font.clone()).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        x = x1 + gap / 3 + width + gap;
    }
    Ok(())
}

/// Segments of 45° lines `spacing` apart (in pixels) covering the polygon
/// `poly` (any simple polygon, in pixel coordinates): each line cut at the
/// polygon's edges, inside stretches kept.
fn hatching(poly: &[(f64, f64)], spacing: f64) -> Vec<[(i32, i32); 2]> {
    // lines x + y = c (pixel y points down: they rise to the right)
    let w: Vec<f64> = poly.iter().map(|p| p.0 + p.1).collect();
    let (lo, hi) = w
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let mut segments = Vec::new();
    if !(hi - lo).is_finite() || spacing <= 0.0 {
        return segments;
    }
    let mut c = (lo / spacing).floor() * spacing + 0.5 * spacing;
    while c < hi {
        let mut xs: Vec<f64> = Vec::new();
        for k in 0..poly.len() {
            let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
            let (wp, wq) = (w[k], w[(k + 1) % poly.len()]);
            if (wp - c) * (wq - c) < 0.0 {
                let t = (c - wp) / (wq - wp);
                xs.push(p.0 + t * (q.0 - p.0));
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            let at = |x: f64| (x.round() as i32, (c - x).round() as i32);
            segments.push([at(pair[0]), at(pair[1])]);
        }
        c += spacing;
    }
    segments
}

/// A round length for a scale bar about a fifth of `extent`: 1, 2 or 5
/// times a power of ten.
fn scale_bar_length(extent: f64) -> f64 {
    let target = (extent / 5.0).max(f64::MIN_POSITIVE);
    let p = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v <= target)
        .unwrap_or(p)
}

impl FrameScene<'_> {
    fn draw_tissue<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        l: Layout,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let f = self.frame;
        let points = || f.nodes.iter().chain(&f.vertices);
        let xs = span(points().map(|p| p[0]))?.unwrap_or((0.0, 1.0));
        let ys = span(points().map(|p| p[1]))?.unwrap_or((0.0, 1.0));
        let extent = (xs.1 - xs.0).max(ys.1 - ys.0);
        let extent = if extent > 0.0 { extent } else { 1.0 };
        // the tissue fills the area at equal scales, centred, a scale bar
        // under it
        let (w, h) = area.dim_in_pixel();
        let m = f64::from(l.margin);
        let below = 2.4 * l.label;
        let (aw, ah) = (f64::from(w) - 2.0 * m, f64::from(h) - 2.0 * m - below);
        let scale = (aw / (xs.1 - xs.0).max(extent * 1e-3))
            .min(ah / (ys.1 - ys.0).max(extent * 1e-3))
            .max(1e-12);
        let (cx, cy) = (0.5 * (xs.0 + xs.1), 0.5 * (ys.0 + ys.1));
        let origin = (m + 0.5 * aw - scale * cx, m + 0.5 * ah + scale * cy);
        let local = TissueView { origin, scale };
        let (bx, by) = area.get_base_pixel();
        self.view.set(Some(TissueView {
            origin: (origin.0 + f64::from(bx), origin.1 + f64::from(by)),
            scale,
        }));
        let px = |p: [f64; 3]| local.pixel(p[0], p[1]);
        let pxf = |p: [f64; 3]| (origin.0 + scale * p[0], origin.1 - scale * p[1]);

        // line widths and dot sizes from the typical bar length on screen
        let lengths = |bars: &[[u32; 2]], pts: &[[f64; 3]]| -> Vec<f64> {
            bars.iter()
                .map(|b| {
                    let (p, q) = (pts[b[0] as usize], pts[b[1] as usize]);
                    scale * (p[0] - q[0]).hypot(p[1] - q[1])
                })
                .collect()
        };
        let mut typical = lengths(&f.vertex_bars, &f.vertices);
        if typical.is_empty() {
            typical = lengths(&f.nodal_bars, &f.nodes);
        }
        typical.sort_by(f64::total_cmp);
        let typical = typical.get(typical.len() / 2).copied().unwrap_or(40.0);
        let vertex_w = (typical / 14.0).clamp(1.0, 4.0).round() as u32;
        let nodal_w = if self.nodal.is_some() {
            (vertex_w / 2).max(1)
        } else {
            1
        };
        let node_r = (typical / 22.0).clamp(1.0, 3.0).round() as i32;

        for (c, cell) in f.cells.iter().enumerate() {
            let fill = self.cells.as_ref().map_or(PLAIN_FILL, |s| s.of(c));
            let corners: Vec<(i32, i32)> =
                cell.iter().map(|&v| px(f.vertices[v as usize])).collect();
            area.draw(&Polygon::new(corners, fill.filled()))?;
        }
        if let Some((_, flags)) = self.hatched {
            let spacing = (typical / 6.0).clamp(4.0, 10.0);
            for (cell, _) in f.cells.iter().zip(flags).filter(|(_, v)| **v != 0.0) {
                let poly: Vec<(f64, f64)> =
                    cell.iter().map(|&v| pxf(f.vertices[v as usize])).collect();
                for segment in hatching(&poly, spacing) {
                    area.draw(&PathElement::new(segment.to_vec(), HATCH.stroke_width(1)))?;
                }
            }
        }
        for (k, b) in f.nodal_bars.iter().enumerate() {
            let colour = self.nodal.as_ref().map_or(NODAL_BAR, |s| s.of(k));
            let ends = vec![px(f.nodes[b[0] as usize]), px(f.nodes[b[1] as usize])];
            area.draw(&PathElement::new(ends, colour.stroke_width(nodal_w)))?;
        }
        let vertex_bar =
            |b: &[u32; 2]| vec![px(f.vertices[b[0] as usize]), px(f.vertices[b[1] as usize])];
        if let Some((_, flags)) = self.outlined {
            for (b, _) in f.vertex_bars.iter().zip(flags).filter(|(_, v)| **v != 0.0) {
                area.draw(&PathElement::new(
                    vertex_bar(b),
                    OUTLINE.stroke_width(vertex_w + 4),
                ))?;
            }
        }
        for (k, b) in f.vertex_bars.iter().enumerate() {
            let colour = self.vertex.as_ref().map_or(VERTEX_BAR, |s| s.of(k));
            area.draw(&PathElement::new(
                vertex_bar(b),
                colour.stroke_width(vertex_w),
            ))?;
        }
        for p in &f.nodes {
            area.draw(&Circle::new(px(*p), node_r, NODE.filled()))?;
        }

        // the scale bar, under the tissue's left end
        let length = scale_bar_length(extent);
        let (x0, y_bottom) = (origin.0 + scale * xs.0, origin.1 - scale * ys.0);
        let y = (y_bottom + 1.0 * l.label) as i32;
        let x0 = x0 as i32;
        let x1 = x0 + (length * scale).round() as i32;
        area.draw(&PathElement::new(
            vec![(x0, y), (x1, y)],
            BLACK.stroke_width(3),
        ))?;
        area.draw(&Text::new(
            format!("{} ℓ", short(length)),
            (x1 + (0.5 * l.label) as i32, y),
            TextStyle::from((FONT, l.label).into_font()).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        Ok(())
    }
}

/// A vertical colour bar of `scale`: its label above (wrapped to the
/// area), its ticks on the right, its min and max below.
fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scale: &ColourScale<'_>,
    l: Layout,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, _) = area.dim_in_pixel();
    let font = (FONT, l.label).into_font();
    let lines = wrap(area, scale.label, &font, w.saturating_sub(l.margin))?;
    let line_h = (l.label * 1.3) as u32;
    let caption_h = l.margin + line_h * lines.len() as u32;
    let (caption, body) = area.split_vertically(caption_h);
    for (k, line) in lines.iter().enumerate() {
        caption.draw(&Text::new(
            line.as_str(),
            (
                (w / 2) as i32,
                (l.margin + line_h * k as u32 + line_h / 2) as i32,
            ),
            TextStyle::from(font.clone()).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
    }
    let (lo, hi) = widen(scale.lo, scale.hi, 0.0);
    let uniform = scale.hi <= scale.lo;
    let mut chart = ChartBuilder::on(&body)
        .margin_top(l.margin / 2)
        .margin_bottom(l.margin)
        .margin_right(l.margin / 2)
        .x_label_area_size((l.label * 3.6) as u32)
        .right_y_label_area_size((l.label * 5.0) as u32)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    let fy = tick_format(lo, hi);
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .set_all_tick_mark_size((l.label * 0.4) as u32)
        .label_style((FONT, l.label))
        .y_label_formatter(&fy)
        .axis_style(BLACK.stroke_width(1))
        .draw()?;
    let bands = 128;
    chart.draw_series((0..bands).map(|k| {
        let a = lo + (hi - lo) * k as f64 / bands as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / bands as f64;
        let colour = if uniform {
            scale.map.at(0.5)
        } else {
            scale.colour(0.5 * (a + b))
        };
        Rectangle::new([(0.0, a), (1.0, b)], colour.filled())
    }))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.stroke_width(1),
    )))?;
    // the values' own range (a centred scale spans more than they do)
    let (vlo, vhi) = span(scale.values.iter().copied())?.unwrap_or((0.0, 0.0));
    let (_, h) = body.dim_in_pixel();
    let text = TextStyle::from(font).color(&BLACK);
    let y_min = h as i32 - (l.label * 3.2) as i32;
    body.draw(&Text::new(
        format!("min {}", short(vlo)),
        (l.margin as i32, y_min),
        text.clone(),
    ))?;
    body.draw(&Text::new(
        format!("max {}", short(vhi)),
        (l.margin as i32, y_min + (l.label * 1.4) as i32),
        text,
    ))?;
    Ok(())
}

/// `text` broken at spaces into lines at most `width` pixels wide (a
/// word wider than that gets a line of its own).
fn wrap<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    font: &FontDesc<'_>,
    width: u32,
) -> Result<Vec<String>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let mut lines: Vec<String> = Vec::new();
    for word in text.split_whitespace() {
        match lines.last_mut() {
            Some(line)
                if area
                    .estimate_text_size(&format!("{line} {word}"), &TextStyle::from(font.clone()))?
                    .0
                    <= width =>
            {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    Ok(lines)
}

/// A number in at most four significant digits.
fn short(v: f64) -> String {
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

    #[test]
    fn hatching_covers_a_square_inside_it() {
        let square = [(0.0, 0.0), (20.0, 0.0), (20.0, 20.0), (0.0, 20.0)];
        let lines = hatching(&square, 4.0);
        assert_eq!(lines.len(), 10, "x + y from 0 to 40, every 4");
        for [a, b] in lines {
            for p in [a, b] {
                assert!((0..=20).contains(&p.0) && (0..=20).contains(&p.1), "{p:?}");
            }
        }
        // a non-convex L: a line through both arms is cut twice
        let l = [
            (0.0, 0.0),
            (30.0, 0.0),
            (30.0, 10.0),
            (10.0, 10.0),
            (10.0, 30.0),
            (0.0, 30.0),
        ];
        assert!(hatching(&l, 3.0).len() > hatching(&square, 3.0).len());
        assert!(hatching(&[], 3.0).is_empty());
    }

    #[test]
    fn scale_bars_are_round() {
        assert_eq!(scale_bar_length(10.0), 2.0);
        assert_eq!(scale_bar_length(30.0), 5.0);
        assert_eq!(scale_bar_length(4.0), 0.5);
        assert_eq!(scale_bar_length(100.0), 20.0);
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
}
