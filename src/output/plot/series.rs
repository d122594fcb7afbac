//! Time series as lines with a legend, their events as dashed lines.

use super::{Canvas, DrawResult, FONT, Layout, Scene, render, span, tick_format, widen};
use crate::output::OutputError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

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
/// (`.png` or `.svg`) of `size` (pixels, or a [`Canvas`] for print).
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
    size: impl Into<Canvas>,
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
    size: impl Into<Canvas>,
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
    render(path, size.into(), &scene)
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
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, l: Layout) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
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
        let width = ((l.label / 7.0).clamp(1.0, 4.0) as u32).max(l.line);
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
