//! The pictures of a run: the tissue figure of a frame, the energies over
//! the run, each drawn in every format asked for.

use crate::output::{self, Colouring, Frame, ImageFormats, Mark, TissueFigure};
use std::path::Path;

/// The picture of a tissue frame — of what the frame has: cells by area
/// change on a diverging map (white: unchanged), each network's bars by
/// tension with its own colour bar, ablated cells hatched, the wound ring
/// outlined.
fn tissue_figure<'a>(frame: &Frame, title: &'a str) -> TissueFigure<'a> {
    let has = |fields: &[output::Field], name: &str| fields.iter().any(|f| f.name == name);
    TissueFigure {
        title,
        cells: has(&frame.cell_fields, "area_change")
            .then(|| Colouring::centred("area_change", "cells: area change A/A0 − 1")),
        nodal_bars: has(&frame.nodal_bar_fields, "tension")
            .then(|| Colouring::new("tension", "nodal-bar tension (E/ℓ)")),
        vertex_bars: has(&frame.vertex_bar_fields, "tension")
            .then(|| Colouring::new("tension", "vertex-bar tension (E/ℓ)")),
        hatched: has(&frame.cell_fields, "ablated").then_some(Mark {
            field: "ablated",
            legend: "ablated cells",
        }),
        outlined: has(&frame.vertex_bar_fields, "wound_ring").then_some(Mark {
            field: "wound_ring",
            legend: "wound ring",
        }),
    }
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

/// Draws picture `stem` of the tissue `frame` ([`tissue_figure`]) in
/// every format of `formats`.
pub(super) fn draw_tissue(
    out: &Path,
    stem: &str,
    formats: ImageFormats,
    frame: &Frame,
    title: &str,
) -> Result<(), output::OutputError> {
    let figure = tissue_figure(frame, title);
    draw_pictures(out, stem, formats, |path| {
        output::plot_tissue(path, frame, &figure, output::DEFAULT_PLOT_SIZE).map(|_| ())
    })
}

/// Draws `energies.png` (and the other formats): the energy of each
/// network of `steps` (`(x, energies)`) over `x`, the events marked.
pub(super) fn draw_energies<'s>(
    out: &Path,
    name: &str,
    formats: ImageFormats,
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
            output::DEFAULT_PLOT_SIZE,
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
