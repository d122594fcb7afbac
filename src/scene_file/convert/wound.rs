//! The `[wound]` table: the phases, the choice of ablated cells (one of
//! four selectors) and the ring factor (a step or a schedule).

use super::super::SceneFileError;
use super::super::context::Context;
use super::super::raw::WoundRaw;
use crate::pipeline::SceneError;
use crate::scenes::wound::{Disc, RingSchedule, WoundRegion};
use toml::Spanned;

/// The keys of `[wound]` that choose the ablated cells, each a selector
/// of its own (`centre_x`/`centre_y` place the disc of `ablated_cells`).
pub(in super::super) const SELECTORS: &[&[&str]] = &[
    &["ablated_cells", "centre_x", "centre_y"],
    &["cells"],
    &["polygon"],
    &["discs"],
];

/// The keys of `[wound]` that give the ring factor: a step or a schedule.
pub(in super::super) const RING: &[&[&str]] = &[&["ring_factor"], &["ring_schedule"]];

/// What `[wound]` says beyond the phases.
pub(super) struct WoundKeys {
    pub(super) ablated_cells: usize,
    pub(super) centre: Option<[f64; 2]>,
    pub(super) region: Option<WoundRegion>,
    pub(super) ring_factor: f64,
    pub(super) ring_schedule: Option<RingSchedule>,
}

/// A scene-level check's error at the span of the key it names.
fn at<T>(cx: &Context<'_>, key: &str, v: &Spanned<T>, e: SceneError) -> SceneFileError {
    let why = match e {
        SceneError::Invalid { why, .. } => why,
        e => e.to_string(),
    };
    cx.at(key, v, why)
}

/// The ablated cells and the ring factor of `w`: exactly one selector and
/// one of `ring_factor`, `ring_schedule`; errors name the keys.
pub(super) fn keys(cx: &Context<'_>, w: &WoundRaw) -> Result<WoundKeys, SceneFileError> {
    // which selectors are given, with the line of each
    let given: Vec<(&str, usize)> = [
        (
            "wound.ablated_cells",
            w.ablated_cells.as_ref().map(|v| v.span().start),
        ),
        (
            "wound.centre_x",
            w.centre_x.as_ref().map(|v| v.span().start),
        ),
        (
            "wound.centre_y",
            w.centre_y.as_ref().map(|v| v.span().start),
        ),
        ("wound.cells", w.cells.as_ref().map(|v| v.span().start)),
        ("wound.polygon", w.polygon.as_ref().map(|v| v.span().start)),
        ("wound.discs", w.discs.as_ref().map(|v| v.span().start)),
    ]
    .into_iter()
    .filter_map(|(k, at)| at.map(|at| (k, cx.line_of(at))))
    .collect();
    let group = |key: &str| SELECTORS.iter().position(|g| g.contains(&&key[6..]));
    if let Some(&(first, _)) = given.first()
        && let Some(&(second, line)) = given.iter().find(|(k, _)| group(k) != group(first))
    {
        return Err(cx.error(
            second,
            line,
            format!(
                "{first} and {second} both choose the ablated cells: keep one of \
                 wound.ablated_cells (with centre_x/centre_y), cells, polygon, discs"
            ),
        ));
    }
    let region = if let Some(ids) = &w.cells {
        let mut cells = Vec::with_capacity(ids.get_ref().len());
        for &id in ids.get_ref() {
            let id = u32::try_from(id).map_err(|_| {
                cx.at(
                    "wound.cells",
                    ids,
                    format!("{id} is not a cell id (a node index ≥ 0)"),
                )
            })?;
            cells.push(id);
        }
        Some((WoundRegion::Cells(cells), ids.span().start))
    } else if let Some(p) = &w.polygon {
        Some((WoundRegion::Polygon(p.get_ref().clone()), p.span().start))
    } else if let Some(d) = &w.discs {
        let mut discs = Vec::with_capacity(d.get_ref().len());
        for (k, &[x, y, n]) in d.get_ref().iter().enumerate() {
            if !(n.fract() == 0.0 && (1.0..=f64::from(u32::MAX)).contains(&n)) {
                let why = format!(
                    "disc {k} ablates {n} cells: give [x, y, cells], cells a whole number ≥ 1"
                );
                return Err(cx.at("wound.discs", d, why));
            }
            discs.push(Disc {
                centre: [x, y],
                cells: n as usize,
            });
        }
        Some((WoundRegion::Discs(discs), d.span().start))
    } else {
        None
    };
    let (ablated_cells, centre, region) = match region {
        Some((region, start)) => {
            if let Err(e) = region.validate() {
                let why = match e {
                    SceneError::Invalid { why, .. } => why,
                    e => e.to_string(),
                };
                return Err(cx.error(region.key(), cx.line_of(start), why));
            }
            (0, None, Some(region))
        }
        None => {
            let Some(n) = &w.ablated_cells else {
                return Err(cx.error(
                    "wound.ablated_cells",
                    cx.table_line("wound"),
                    "no ablated cells chosen: give one of wound.ablated_cells (the cells nearest \
                     wound.centre_x/centre_y, the centre by default), wound.cells (ids), \
                     wound.polygon (a region), wound.discs (several wounds)",
                ));
            };
            let centre = match (&w.centre_x, &w.centre_y) {
                (None, None) => None,
                (Some(x), Some(y)) => Some([
                    cx.float("wound.centre_x", x, f64::is_finite, "finite")?,
                    cx.float("wound.centre_y", y, f64::is_finite, "finite")?,
                ]),
                (Some(x), None) => {
                    return Err(cx.at(
                        "wound.centre_x",
                        x,
                        "wound.centre_x without wound.centre_y: give both (the wound's centre), or neither (the centroid of the nodes)",
                    ));
                }
                (None, Some(y)) => {
                    return Err(cx.at(
                        "wound.centre_y",
                        y,
                        "wound.centre_y without wound.centre_x: give both (the wound's centre), or neither (the centroid of the nodes)",
                    ));
                }
            };
            (cx.count("wound.ablated_cells", n, 1)?, centre, None)
        }
    };
    let (ring_factor, ring_schedule) = match (&w.ring_factor, &w.ring_schedule) {
        (Some(_), Some(s)) => {
            return Err(cx.at(
                "wound.ring_schedule",
                s,
                "wound.ring_factor and wound.ring_schedule both give the ring factor: keep one \
                 (ring_factor: a step at the ring phase; ring_schedule: [t, factor] points)",
            ));
        }
        (None, None) => {
            return Err(cx.error(
                "wound.ring_factor",
                cx.table_line("wound"),
                "no ring factor: give wound.ring_factor (a step after ring_delay) or \
                 wound.ring_schedule ([t, factor] points)",
            ));
        }
        (Some(f), None) => (cx.float("wound.ring_factor", f, |x| x > 0.0, "> 0")?, None),
        (None, Some(s)) => {
            let schedule = RingSchedule {
                points: s.get_ref().clone(),
            };
            schedule
                .validate()
                .map_err(|e| at(cx, "wound.ring_schedule", s, e))?;
            (1.0, Some(schedule))
        }
    };
    Ok(WoundKeys {
        ablated_cells,
        centre,
        region,
        ring_factor,
        ring_schedule,
    })
}
