//! A frame as a tissue: cells and each network's bars coloured by fields
//! of their own with their colour bars (stacked in one narrow column),
//! flagged cells hatched and left out of the colour range, flagged bars
//! outlined, a scale bar.

use super::colour::{ColourMap, ColourScale, Colouring, GREYS, VIRIDIS};
use super::{Canvas, DrawResult, FONT, Layout, Scene, render, short, span, tick_format, widen};
use crate::output::OutputError;
use crate::output::frame::{Field, Frame};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::error::Error;
use std::path::Path;

/// Draws `frame` as a tissue at `path` (`.png` or `.svg`) of `size`
/// (pixels, or a [`Canvas`] for print), titled `title`, its cells filled by the cell field `field` on
/// a sequential map with its colour bar (`None`: a plain fill), nodal bars
/// light grey, vertex bars dark — [`plot_tissue`] with only the cells
/// coloured.
pub fn plot_frame(
    path: impl AsRef<Path>,
    frame: &Frame,
    field: Option<&str>,
    title: &str,
    size: impl Into<Canvas>,
) -> Result<(), OutputError> {
    let figure = TissueFigure {
        title,
        cells: field.map(|f| Colouring::new(f, f)),
        ..TissueFigure::default()
    };
    plot_tissue(path, frame, &figure, size).map(|_| ())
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
    /// A cell flag: the cells where it is 1 are left out of the cells'
    /// colour scale — they set no limit, and are filled a neutral grey
    /// (e.g. `ablated`: a wound's cells, whose area change would wash out
    /// the intact cells').
    pub excluded: Option<&'a str>,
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
    /// The widths of the vertex and of the nodal bars (pixels).
    bar_widths: (u32, u32),
    /// The width of the column of colour bars (pixels; 0 without one).
    colour_bars: u32,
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

    /// The line widths of the vertex bars and of the nodal bars (pixels):
    /// from the bars' length on the picture, at least 2 and 1 pixels on
    /// the screen, 0.75 and 0.5 pt in print.
    pub fn bar_widths(&self) -> (u32, u32) {
        self.bar_widths
    }

    /// The width of the column the colour bars are stacked in (pixels; 0
    /// when nothing is coloured).
    pub fn colour_bars_width(&self) -> u32 {
        self.colour_bars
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
/// (pixels, or a [`Canvas`] for print: texts and lines in points) as
/// `figure` says: the tissue at equal scales with a scale bar (no axes),
/// the colour bar of each coloured network beside it, stacked in one
/// column of 5.5 label sizes (at most a fifth of the width), the legend of
/// the marks under the title. Returns where the tissue is on the picture,
/// its bars' widths and the colour bars' column.
///
/// The frame is validated first ([`Frame::validate`]); a field the frame
/// does not have is an error naming those it has.
pub fn plot_tissue<'a>(
    path: impl AsRef<Path>,
    frame: &'a Frame,
    figure: &TissueFigure<'a>,
    size: impl Into<Canvas>,
) -> Result<TissueView, OutputError> {
    let path = path.as_ref();
    frame.validate().map_err(|source| OutputError::Frame {
        path: path.to_path_buf(),
        source,
    })?;
    let excluded = figure
        .excluded
        .map(|name| find_field(path, &frame.cell_fields, name, "cells"))
        .transpose()?
        .map(|f| f.values.as_slice());
    let cells = colour_scale(
        path,
        &frame.cell_fields,
        figure.cells,
        ("cells", &VIRIDIS),
        excluded,
    )?;
    let nodal = colour_scale(
        path,
        &frame.nodal_bar_fields,
        figure.nodal_bars,
        ("nodal bars", &GREYS),
        None,
    )?;
    let vertex = colour_scale(
        path,
        &frame.vertex_bar_fields,
        figure.vertex_bars,
        ("vertex bars", &VIRIDIS),
        None,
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
    render(path, size.into(), &scene)?;
    Ok(scene.view.get().unwrap_or(TissueView {
        origin: (0.0, 0.0),
        scale: 1.0,
        bar_widths: (1, 1),
        colour_bars: 0,
    }))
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

/// The colour scale of `how` over `fields` of `elements` (`None` when not
/// coloured), on `sequential` unless centred, the elements flagged in
/// `excluded` left out.
fn colour_scale<'a>(
    path: &Path,
    fields: &'a [Field],
    how: Option<Colouring<'a>>,
    (elements, sequential): (&'static str, &'static ColourMap),
    excluded: Option<&'a [f64]>,
) -> Result<Option<ColourScale<'a>>, OutputError> {
    let Some(how) = how else {
        return Ok(None);
    };
    let field = find_field(path, fields, how.field, elements)?;
    ColourScale::new(field, how, sequential, excluded)
        .map(Some)
        .map_err(|what| OutputError::Invalid {
            path: path.to_path_buf(),
            what: format!("field `{}`: {what}", how.field),
        })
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
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, l: Layout) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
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
            // the hatched cells' swatch grey when they are left out of
            // the colour scale, as they are drawn
            let fill = match &self.cells {
                Some(s) if s.excluded.is_some() => super::colour::EXCLUDED_FILL,
                _ => WHITE,
            };
            draw_legend(&top, &marks, ((l.title * 2.3) as i32, fill), l)?;
        }
        let scales: Vec<&ColourScale<'_>> = [&self.cells, &self.nodal, &self.vertex]
            .into_iter()
            .flatten()
            .collect();
        // one narrow column (5.5 label sizes, at most a fifth of the
        // width: 9 % of a 1200 × 800 picture, 20 % of a one-column paper
        // figure) holds the colour bars, one above the other
        let (w, h) = body.dim_in_pixel();
        let column = if scales.is_empty() {
            0
        } else {
            ((l.label * 5.5) as u32).clamp(60.min(w / 5), w / 5)
        };
        let (tissue, mut bars) = body.split_horizontally(w - column);
        self.draw_tissue(&tissue, l, column)?;
        let each = h / (scales.len() as u32).max(1);
        for scale in scales {
            let (bar, rest) = bars.split_vertically(each);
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
    (y, fill): (i32, RGBColor),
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
            area.draw(&Rectangle::new([(x0, y0), (x1, y1)], fill.filled()))?;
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
    /// Draws the tissue on `area` (`column`: the colour bars' width, for
    /// the view).
    fn draw_tissue<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        l: Layout,
        column: u32,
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
        let local = TissueView {
            origin,
            scale,
            bar_widths: (1, 1),
            colour_bars: column,
        };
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
        // at least 2 and 1 pixels on the screen, 0.75 and 0.5 pt in print
        // (`l.line`: 1 pixel, 0.5 pt), so that 361 cells stay readable
        let vertex_w =
            ((typical / 14.0).clamp(1.0, 4.0).round() as u32).max(l.line + l.line / 2 + 1);
        let nodal_w = if self.nodal.is_some() {
            (vertex_w / 2).max(l.line)
        } else {
            l.line
        };
        let node_r = ((typical / 22.0).clamp(1.0, 3.0).round() as i32).max(l.line as i32);
        let (bx, by) = area.get_base_pixel();
        self.view.set(Some(TissueView {
            origin: (origin.0 + f64::from(bx), origin.1 + f64::from(by)),
            bar_widths: (vertex_w, nodal_w),
            ..local
        }));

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
            BLACK.stroke_width(3.max(2 * l.line)),
        ))?;
        area.draw(&Text::new(
            format!("{} ℓ", short(length)),
            (x1 + (0.5 * l.label) as i32, y),
            TextStyle::from((FONT, l.label).into_font()).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        Ok(())
    }
}

/// A vertical colour bar of `scale` filling `area`: its label above
/// (wrapped to the area), its ticks on the right, the range of the values
/// it colours (a shared or centred scale spans more) marked by two black
/// triangles on its left edge.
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
    let lines = wrap(area, scale.label, &font, w.saturating_sub(l.margin / 2))?;
    let line_h = (l.label * 1.25) as u32;
    let caption_h = l.margin / 2 + line_h * lines.len() as u32;
    let (caption, body) = area.split_vertically(caption_h);
    for (k, line) in lines.iter().enumerate() {
        caption.draw(&Text::new(
            line.as_str(),
            (
                (w / 2) as i32,
                (l.margin / 2 + line_h * k as u32 + line_h / 2) as i32,
            ),
            TextStyle::from(font.clone()).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
    }
    let (lo, hi) = widen(scale.lo, scale.hi, 0.0);
    let uniform = scale.hi <= scale.lo;
    let mut chart = ChartBuilder::on(&body)
        .margin_top(l.margin / 2)
        .margin_bottom(l.margin)
        .margin_left(l.margin / 2)
        .margin_right(l.margin / 4)
        .right_y_label_area_size((l.label * 3.3) as u32)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    let fy = tick_format(lo, hi);
    // as many ticks as fit without their labels touching (3 to 6)
    let (_, bar_h) = chart.plotting_area().dim_in_pixel();
    let ticks = ((f64::from(bar_h) / (l.label * 1.3)) as usize).clamp(3, 6);
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(ticks)
        .set_all_tick_mark_size((l.label * 0.4) as u32)
        .label_style((FONT, l.label))
        .y_label_formatter(&fy)
        .axis_style(BLACK.stroke_width(l.line))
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
        BLACK.stroke_width(l.line),
    )))?;
    // the values' own range: a triangle pointing in at each end
    if let Some((vlo, vhi)) = scale.own_range()?.filter(|_| !uniform) {
        let d = 0.04 * (hi - lo);
        for v in [vlo, vhi].map(|v| v.clamp(lo, hi)) {
            let corners = vec![(0.0, v - d), (0.0, v + d), (0.35, v)];
            chart.draw_series(std::iter::once(Polygon::new(corners, BLACK.filled())))?;
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
