//! Pictures: time series as lines, a frame as a coloured tissue.
//!
//! Rendering uses plotters' bitmap (PNG) or SVG backend — chosen by the
//! file's extension — with the DejaVu Sans font embedded in the binary, so
//! no system font library is needed.

use super::frame::Frame;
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
    let all = || series.iter().flat_map(|(_, p)| p.iter());
    let x = span(all().map(|p| p.0)).map_err(invalid)?;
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
        x: (x0, x1),
        y: (y0, y1),
        empty,
    };
    render(path, size, &scene)
}

/// Draws `frame` as a tissue at `path` (`.png` or `.svg`) of `size`
/// pixels, with equal scales on both axes: cell polygons filled by the
/// viridis colour map of the cell field `field` with a colour bar giving its
/// range (`None`: a plain fill), nodal bars as thin light-grey lines,
/// vertex bars as dark lines, nodes as small dots.
///
/// The frame is validated first ([`Frame::validate`]); a field the frame
/// does not have is an error listing those it has.
pub fn plot_frame(
    path: impl AsRef<Path>,
    frame: &Frame,
    field: Option<&str>,
    title: &str,
    size: (u32, u32),
) -> Result<(), OutputError> {
    let path = path.as_ref();
    frame.validate().map_err(|source| OutputError::Frame {
        path: path.to_path_buf(),
        source,
    })?;
    let field = match field {
        None => None,
        Some(name) => Some(
            frame
                .cell_field(name)
                .ok_or_else(|| OutputError::UnknownField {
                    path: path.to_path_buf(),
                    field: name.to_string(),
                    available: frame.cell_fields.iter().map(|f| f.name.clone()).collect(),
                })?,
        ),
    };
    let colours = match field {
        None => None,
        Some(f) => {
            let (lo, hi) = span(f.values.iter().copied())
                .map_err(|what| OutputError::Invalid {
                    path: path.to_path_buf(),
                    what: format!("field `{}`: {what}", f.name),
                })?
                .unwrap_or((0.0, 0.0));
            Some(ColourScale {
                name: &f.name,
                values: &f.values,
                lo,
                hi,
            })
        }
    };
    let scene = FrameScene {
        frame,
        title,
        colours,
    };
    render(path, size, &scene)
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

/// A cell field mapped to colours.
struct ColourScale<'a> {
    name: &'a str,
    values: &'a [f64],
    lo: f64,
    hi: f64,
}

impl ColourScale<'_> {
    /// The colour of `v`: its place in `[lo, hi]` (the middle for a zero
    /// range) on viridis.
    fn colour(&self, v: f64) -> RGBColor {
        let t = if self.hi > self.lo {
            (v - self.lo) / (self.hi - self.lo)
        } else {
            0.5
        };
        viridis(t)
    }
}

/// Viridis (matplotlib's perceptually uniform map) at `t ∈ [0, 1]`, by
/// linear interpolation between nine samples.
fn viridis(t: f64) -> RGBColor {
    const SAMPLES: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.5
    };
    let s = t * (SAMPLES.len() - 1) as f64;
    let k = (s.floor() as usize).min(SAMPLES.len() - 2);
    let f = s - k as f64;
    let (a, b) = (SAMPLES[k], SAMPLES[k + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + f * (f64::from(q) - f64::from(p))).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

struct FrameScene<'a> {
    frame: &'a Frame,
    title: &'a str,
    colours: Option<ColourScale<'a>>,
}

/// The fill of cells when no field is plotted.
const PLAIN_FILL: RGBColor = RGBColor(222, 226, 206);
/// Vertex bars.
const VERTEX_BAR: RGBColor = RGBColor(25, 25, 25);
/// Nodal bars.
const NODAL_BAR: RGBColor = RGBColor(175, 175, 175);
/// Nodes.
const NODE: RGBColor = RGBColor(200, 30, 30);

impl Scene for FrameScene<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let l = Layout::of(root.dim_in_pixel());
        root.fill(&WHITE)?;
        let band = (l.title * 2.0) as u32;
        let (top, body) = root.split_vertically(band);
        let (w, _) = top.dim_in_pixel();
        top.draw(&Text::new(
            self.title,
            ((w / 2) as i32, (band / 2) as i32),
            TextStyle::from((FONT, l.title).into_font().style(FontStyle::Bold))
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
        let (w, _) = body.dim_in_pixel();
        let (tissue, bar) = match &self.colours {
            Some(_) => {
                let bar_w = ((l.label * 9.0) as u32).clamp(40, w / 3);
                let (a, b) = body.split_horizontally(w - bar_w);
                (a, Some(b))
            }
            None => (body, None),
        };
        self.draw_tissue(&tissue, l)?;
        if let (Some(area), Some(scale)) = (bar, &self.colours) {
            draw_colour_bar(&area, scale, l)?;
        }
        Ok(())
    }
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
        let xs = span(points().map(|p| p[0]))?;
        let ys = span(points().map(|p| p[1]))?;
        let ((x0, x1), (y0, y1)) = match (xs, ys) {
            (Some(x), Some(y)) => {
                // Equal margins in data units, from the larger extent.
                let ext = (x.1 - x.0).max(y.1 - y.0);
                let ext = if ext > 0.0 { ext } else { 1.0 };
                let pad = 0.03 * ext;
                let grow = |(a, b): (f64, f64)| {
                    if b - a > 0.0 {
                        (a - pad, b + pad)
                    } else {
                        (a - 0.5 * ext, b + 0.5 * ext)
                    }
                };
                (grow(x), grow(y))
            }
            _ => ((0.0, 1.0), (0.0, 1.0)),
        };
        let x_area = (l.label * 2.0 + l.desc * 1.6) as u32;
        let y_area = (l.label * 4.2 + l.desc * 1.4) as u32;
        let builder = || {
            let mut b = ChartBuilder::on(area);
            b.margin(l.margin)
                .x_label_area_size(x_area)
                .y_label_area_size(y_area);
            b
        };
        // Equal aspect: widen one range so that a data unit spans as many
        // pixels in x as in y (the probe only measures the plotting area).
        let (pw, ph) = builder()
            .build_cartesian_2d(x0..x1, y0..y1)?
            .plotting_area()
            .dim_in_pixel();
        let (pw, ph) = (f64::from(pw.max(1)), f64::from(ph.max(1)));
        let scale = (pw / (x1 - x0)).min(ph / (y1 - y0));
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (hx, hy) = (0.5 * pw / scale, 0.5 * ph / scale);
        let (x0, x1, y0, y1) = (cx - hx, cx + hx, cy - hy, cy + hy);

        let mut chart = builder().build_cartesian_2d(x0..x1, y0..y1)?;
        let fx = tick_format(x0, x1);
        let fy = tick_format(y0, y1);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x")
            .y_desc("y")
            .label_style((FONT, l.label))
            .axis_desc_style((FONT, l.desc))
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .axis_style(BLACK.stroke_width(1))
            .draw()?;

        // Line widths and dot sizes from the typical bar length on screen.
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
        let vertex_w = (typical / 18.0).clamp(1.0, 3.0).round() as u32;
        let node_r = (typical / 14.0).clamp(1.0, 4.0).round() as i32;

        let vertex = |v: u32| {
            let p = f.vertices[v as usize];
            (p[0], p[1])
        };
        let node = |n: u32| {
            let p = f.nodes[n as usize];
            (p[0], p[1])
        };
        chart.draw_series(f.cells.iter().enumerate().map(|(c, cell)| {
            let fill = self
                .colours
                .as_ref()
                .map_or(PLAIN_FILL, |s| s.colour(s.values[c]));
            Polygon::new(
                cell.iter().map(|&v| vertex(v)).collect::<Vec<_>>(),
                fill.filled(),
            )
        }))?;
        chart.draw_series(
            f.nodal_bars
                .iter()
                .map(|b| PathElement::new(vec![node(b[0]), node(b[1])], NODAL_BAR.stroke_width(1))),
        )?;
        chart.draw_series(f.vertex_bars.iter().map(|b| {
            PathElement::new(
                vec![vertex(b[0]), vertex(b[1])],
                VERTEX_BAR.stroke_width(vertex_w),
            )
        }))?;
        chart.draw_series(
            f.nodes
                .iter()
                .map(|p| Circle::new((p[0], p[1]), node_r, NODE.filled())),
        )?;
        Ok(())
    }
}

/// A vertical colour bar of `scale` with its ticks, its name above and its
/// min/max below.
fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scale: &ColourScale<'_>,
    l: Layout,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (lo, hi) = widen(scale.lo, scale.hi, 0.0);
    let uniform = scale.hi <= scale.lo;
    let mut chart = ChartBuilder::on(area)
        .caption(scale.name, (FONT, l.desc))
        .margin_top(l.margin)
        .margin_bottom(l.margin)
        .margin_right(l.margin / 2)
        .x_label_area_size((l.label * 3.6) as u32)
        .right_y_label_area_size((l.label * 5.5) as u32)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    let fy = tick_format(lo, hi);
    let fmin = format!("min {}", short(scale.lo));
    let fmax = format!("max {}", short(scale.hi));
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
            viridis(0.5)
        } else {
            scale.colour(0.5 * (a + b))
        };
        Rectangle::new([(0.0, a), (1.0, b)], colour.filled())
    }))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.stroke_width(1),
    )))?;
    let (_, h) = area.dim_in_pixel();
    let text = TextStyle::from((FONT, l.label).into_font()).color(&BLACK);
    let y_min = h as i32 - (l.label * 3.2) as i32;
    area.draw(&Text::new(fmin, (l.margin as i32, y_min), text.clone()))?;
    area.draw(&Text::new(
        fmax,
        (l.margin as i32, y_min + (l.label * 1.4) as i32),
        text,
    ))?;
    Ok(())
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
    fn viridis_ends_and_clamps() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(f64::NAN), viridis(0.5));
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
