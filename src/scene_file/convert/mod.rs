//! The scene file as a scene: every value checked (range, type, the
//! keys a law takes) and converted into the library's scene types.

mod shared;
pub(super) mod wound;

use super::context::Context;
use super::raw::{BranchRaw, File};
use super::{MAX_CUTS_LIMIT, SceneFileError};
use crate::pipeline::Remodel;
use crate::remodel::{Criterion, MapNetworks, MapScope, MapVariant, Prior, RestPolicy};
use crate::scenes::aggregate::AggregateExtension;
use crate::scenes::extension::Extension;
use crate::scenes::stretch::{DEFAULT_MAX_CUTS, MAX_GRID_NODES, Stretch, Surface};
use crate::scenes::wound::WoundHealing;
use crate::scenes::{MAX_STEPS, Scene};
use crate::solver::{ForceScale, NewtonOptions};
use crate::tissue::points::{Centres, centres_from_csv};

/// The largest file of cell centres read (bytes): 4·10⁶ centres of two
/// numbers, comments and blank lines allowed generously (250 bytes a
/// centre).
const MAX_NODES_FILE_BYTES: u64 = 1_000_000_000;
use crate::tissue::{AreaTransfer, Branch, Network, Relaxed, RemodelEvents, TissueSpec};
use crate::topology::tetra::DEFAULT_TOL_Q;
use monolayer_elements::law::Material;
use toml::Spanned;

/// `tissue.relaxed`: the index into [`relaxed_of`].
pub(super) const RELAXED: &[(&str, usize)] = &[("none", 0), ("boundary", 1), ("all", 2)];

/// The relaxed vertices a `tissue.relaxed` index names.
pub(super) fn relaxed_of(index: usize) -> Relaxed {
    [Relaxed::None, Relaxed::TissueBoundary, Relaxed::All][index].clone()
}

/// `geometry.lattice`: square (0) or hexagonal (1).
pub(super) const LATTICES: &[(&str, bool)] = &[("square", false), ("hexagonal", true)];

pub(super) const AREA_TRANSFERS: &[(&str, AreaTransfer)] = &[
    ("keep-reference", AreaTransfer::KeepReference),
    ("keep-pressure", AreaTransfer::KeepPressure),
];

/// `tissue.remodel_events`: when a remodelled topology changes.
pub(super) const REMODEL_EVENTS: &[(&str, RemodelEvents)] = &[
    ("in-step", RemodelEvents::InStep),
    ("per-step", RemodelEvents::PerStep),
];

/// `geometry.surface`: plane, half-cylinder, tilted plane (its angle is
/// `geometry.tilt`).
pub(super) const SURFACES: &[(&str, usize)] =
    &[("plane", 0), ("half-cylinder", 1), ("tilted-plane", 2)];

pub(super) const POLICIES: &[(&str, RestPolicy)] = &[
    ("refresh", RestPolicy::Refresh),
    ("keep", RestPolicy::Keep),
    ("ltensor", RestPolicy::LTensor),
];

pub(super) type Map = Option<(MapNetworks, MapVariant)>;

pub(super) const MAPS: &[(&str, Map)] = &[
    ("none", None),
    ("full", Some((MapNetworks::Full, MapVariant::Consistent))),
    ("split", Some((MapNetworks::Split, MapVariant::Consistent))),
    (
        "split-balanced",
        Some((MapNetworks::SplitBalanced, MapVariant::Consistent)),
    ),
    ("source-full", Some((MapNetworks::Full, MapVariant::Source))),
    (
        "source-split",
        Some((MapNetworks::Split, MapVariant::Source)),
    ),
];

/// `remodel.map_scope`: every bar, or those around the changes (their
/// rings `remodel.map_rings`).
pub(super) const SCOPES: &[(&str, MapScope)] =
    &[("global", MapScope::Global), ("local", MapScope::LOCAL)];

/// `remodel.regularisation`: none, or the criterion (the discrepancy
/// principle's factor is `remodel.discrepancy`).
pub(super) const REGULARISATIONS: &[(&str, Option<Criterion>)] = &[
    ("none", None),
    ("l-curve", Some(Criterion::LCurve)),
    (
        "discrepancy",
        Some(Criterion::Discrepancy(DEFAULT_DISCREPANCY)),
    ),
];

/// `remodel.prior`.
pub(super) const PRIORS: &[(&str, Prior)] = &[
    ("forces", Prior::Forces),
    ("rest-lengths", Prior::RestLengths),
];

/// `remodel.discrepancy` when absent.
pub(super) const DEFAULT_DISCREPANCY: f64 = Criterion::DEFAULT_FACTOR;

/// `newton.criterion`: (the residual test, the step test).
pub(super) const CRITERIA: &[(&str, (bool, bool))] = &[
    ("both", (true, true)),
    ("residual", (true, false)),
    ("step", (false, true)),
];

pub(super) const LAWS: &[(&str, LawName)] = &[
    ("elastic", LawName::Elastic),
    ("active", LawName::Active),
    ("power", LawName::Power),
    ("maxwell", LawName::Maxwell),
    ("dashpot", LawName::Dashpot),
];

#[derive(Clone, Copy, PartialEq)]
pub(super) enum LawName {
    Elastic,
    Active,
    Power,
    Maxwell,
    Dashpot,
}

impl LawName {
    /// The parameters the law takes besides `k`.
    fn parameters(self) -> &'static [&'static str] {
        match self {
            LawName::Elastic => &[],
            LawName::Active => &["gamma", "eps_c"],
            LawName::Power => &["gamma", "eps_c", "n"],
            LawName::Maxwell | LawName::Dashpot => &["eta"],
        }
    }
}

impl File {
    pub(super) fn into_scene(self, cx: &Context<'_>) -> Result<Scene, SceneFileError> {
        let g = &self.geometry;
        let centres = self.centres(cx)?;
        let from_file = matches!(centres, Centres::File { .. });
        // a grid's keys: required for a grid, refused with a file of centres
        let grid_key = |key: &str, present: bool| -> Result<(), SceneFileError> {
            match (present, from_file) {
                (false, false) => Err(cx.error(
                    &format!("geometry.{key}"),
                    cx.table_line("geometry"),
                    format!("missing key `{key}` (or geometry.nodes, a file of cell centres)"),
                )),
                (true, true) => Err(cx.error(
                    &format!("geometry.{key}"),
                    cx.table_line("geometry"),
                    "does not apply to the cell centres of geometry.nodes",
                )),
                _ => Ok(()),
            }
        };
        grid_key("grid", g.grid.is_some())?;
        grid_key("amplitude", g.amplitude.is_some())?;
        grid_key("seed", g.seed.is_some())?;
        if from_file && g.grid_y.is_some() {
            grid_key("grid_y", true)?;
        }
        let grid = match &g.grid {
            Some(v) => cx.count("geometry.grid", v, 1)?,
            None => 0,
        };
        let grid_y = match &g.grid_y {
            Some(v) => Some(cx.count("geometry.grid_y", v, 1)?),
            None => None,
        };
        let amplitude = match &g.amplitude {
            Some(v) => cx.float(
                "geometry.amplitude",
                v,
                |x| (0.0..0.5).contains(&x),
                "in [0, 0.5)",
            )?,
            None => 0.0,
        };
        let seed = match &g.seed {
            Some(v) => cx.count("geometry.seed", v, 0)? as u64,
            None => 0,
        };

        let t = &self.tissue;
        let d = TissueSpec::default();
        let nonneg = |x: f64| x >= 0.0;
        let positive = |x: f64| x > 0.0;
        let area_penalty = cx.float_or(
            "tissue.area_penalty",
            &t.area_penalty,
            d.area_penalty,
            nonneg,
            "≥ 0",
        )?;
        let xi_penalty = cx.float_or(
            "tissue.xi_penalty",
            &t.xi_penalty,
            d.xi_penalty,
            nonneg,
            "≥ 0",
        )?;
        let relaxed = match &t.relaxed {
            Some(v) => cx.choice("tissue.relaxed", v, RELAXED)?,
            None => 0,
        };
        let relaxed = relaxed_of(relaxed);
        let tol_r = cx.float_or(
            "tissue.tol_r",
            &t.tol_r,
            d.tol_r,
            |x| x > 0.0 && x < 1.0,
            "in (0, 1)",
        )?;
        let dt = cx.float_or("tissue.dt", &t.dt, d.dt, positive, "> 0")?;
        let theta = cx.float_or(
            "tissue.theta",
            &t.theta,
            d.theta,
            |x| x > 0.0 && x <= 1.0,
            "in (0, 1]",
        )?;
        let vertex_prestrain = cx.float_or(
            "tissue.vertex_prestrain",
            &t.vertex_prestrain,
            d.vertex_prestrain,
            |x| x > -1.0,
            "> −1",
        )?;
        let network = |name: &str, branches: &[BranchRaw]| -> Result<Network, SceneFileError> {
            let branches = branches
                .iter()
                .enumerate()
                .map(|(i, b)| b.branch(cx, &format!("tissue.{name}[{i}]"), theta, dt))
                .collect::<Result<_, _>>()?;
            Ok(Network { branches })
        };
        let flip_hysteresis = cx.float_or(
            "tissue.flip_hysteresis",
            &t.flip_hysteresis,
            d.flip_hysteresis,
            |x| (0.0..std::f64::consts::PI).contains(&x),
            "in [0, π)",
        )?;
        let area_transfer = match &t.area_transfer {
            Some(v) => cx.choice("tissue.area_transfer", v, AREA_TRANSFERS)?,
            None => d.area_transfer,
        };
        let remodel_events = match &t.remodel_events {
            Some(v) => cx.choice("tissue.remodel_events", v, REMODEL_EVENTS)?,
            None => d.remodel_events,
        };
        let spec = TissueSpec {
            nodal: network("nodal", &t.nodal)?,
            vertex: network("vertex", &t.vertex)?,
            area_penalty,
            relaxed,
            xi_penalty,
            tol_r,
            vertex_prestrain,
            dt,
            theta,
            flip_hysteresis,
            remodel_events,
            area_transfer,
            xi_bound: t.xi_bound.unwrap_or(d.xi_bound),
            fail_on_inversion: t.fail_on_inversion.unwrap_or(d.fail_on_inversion),
            ..TissueSpec::default()
        };

        if spec.nodal.is_empty() && spec.vertex.is_empty() && spec.area_penalty == 0.0 {
            return Err(cx.error(
                "tissue",
                cx.table_line("tissue"),
                "no elements: no [[tissue.nodal]] branch, no [[tissue.vertex]] branch and \
                 area_penalty = 0 (a tissue needs at least one of them)",
            ));
        }
        // the geometry keys of one kind of scene only, refused in the others
        let kind = if self.force.is_some() {
            "force"
        } else if self.wound.is_some() {
            "wound"
        } else {
            "loading"
        };
        let misplaced = [
            (
                "grid_z",
                g.grid_z.as_ref().map(Spanned::span),
                &["force"][..],
            ),
            (
                "surface",
                g.surface.as_ref().map(Spanned::span),
                &["loading"][..],
            ),
            ("tilt", g.tilt.as_ref().map(Spanned::span), &["loading"][..]),
        ];
        for (key, span, kinds) in misplaced {
            if let Some(span) = span
                && !kinds.contains(&kind)
            {
                return Err(cx.error(
                    &format!("geometry.{key}"),
                    cx.line_of(span.start),
                    format!(
                        "applies to [{}] scenes only, not to a [{kind}] scene",
                        kinds.join("], [")
                    ),
                ));
            }
        }
        if let (Some(t), false) = (
            &g.tilt,
            g.surface
                .as_ref()
                .is_some_and(|s| s.get_ref() == "tilted-plane"),
        ) {
            return Err(cx.at(
                "geometry.tilt",
                t,
                "applies with surface = \"tilted-plane\" only",
            ));
        }

        let remodel = match &self.remodel {
            Some(r) => Some(r.remodel(cx)?),
            None => None,
        };
        let mut newton = match &self.newton {
            Some(n) => n.options(cx)?,
            None => NewtonOptions::source(),
        };
        // a file's centres are in a unit of their own, in which the
        // source's absolute force scale 1 means nothing (at a spacing of
        // 1e12 the unrelaxed state meets it): the residual is measured
        // against the problem's gross force unless the file sets a scale
        if from_file
            && self
                .newton
                .as_ref()
                .is_none_or(|n| n.force_scale.is_none() && n.relative.is_none())
        {
            newton.tolerances.force_scale = ForceScale::Gross;
        }
        // a grid too large to allocate is refused here, not by the allocator
        let nodes = (grid.checked_add(1))
            .zip(grid_y.unwrap_or(grid).checked_add(1))
            .and_then(|(a, b)| a.checked_mul(b));
        let nodes = nodes.map(|n| {
            if from_file {
                centres.count(0, 0)
            } else {
                n.max(centres.count(grid, grid_y.unwrap_or(grid)))
            }
        });
        if let (true, Some(file)) = (nodes.is_none_or(|n| n > MAX_GRID_NODES), &g.nodes)
            && from_file
        {
            return Err(cx.at(
                "geometry.nodes",
                file,
                format!(
                    "the file has {} centres, more than {MAX_GRID_NODES}",
                    centres.count(0, 0)
                ),
            ));
        }
        if nodes.is_none_or(|n| n > MAX_GRID_NODES) {
            let message = format!(
                "a grid of {grid} × {} squares has more than {MAX_GRID_NODES} nodes",
                grid_y.unwrap_or(grid)
            );
            // the key's own line, or the --set that gave it
            return Err(match (&g.grid_y, &g.grid) {
                (Some(y), _) if grid_y.unwrap_or(0) > grid => cx.at("geometry.grid_y", y, message),
                (_, Some(v)) => cx.at("geometry.grid", v, message),
                _ => cx.error("geometry.grid", cx.table_line("geometry"), message),
            });
        }

        if let Some(f) = &self.force {
            if let Some(v) = g.nodes.as_ref().or(g.lattice.as_ref()) {
                return Err(cx.at(
                    if g.nodes.is_some() {
                        "geometry.nodes"
                    } else {
                        "geometry.lattice"
                    },
                    v,
                    "an extension scene takes a grid of squares",
                ));
            }
            if self.loading.is_some() || self.wound.is_some() {
                return Err(cx.at(
                    "force",
                    &f.total,
                    "a scene has one of the tables [loading], [wound], [force]",
                ));
            }
            let elastic = matches!(
                spec.nodal.branches.as_slice(),
                [Branch {
                    material: Material::Elastic,
                    ..
                }]
            );
            if !elastic || !spec.vertex.is_empty() || spec.area_penalty != 0.0 {
                return Err(cx.at(
                    "force",
                    &f.total,
                    "an extension scene is cell-centred: one elastic [[tissue.nodal]] branch, \
                     no [[tissue.vertex]], no area penalty",
                ));
            }
            // its one bar law carries the force: a stiffness of 0 holds none
            if let Some(k) = self.tissue.nodal.first().and_then(|b| b.k.as_ref())
                && spec.nodal.branches[0].k.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
            {
                return Err(cx.at(
                    "tissue.nodal[0].k",
                    k,
                    "a [force] scene's bars carry its force: their stiffness must be > 0",
                ));
            }
            // extension scenes and aggregates solve with the scenes'
            // Newton options; a [newton] table would be ignored
            if self.newton.is_some() {
                return Err(cx.error(
                    "newton",
                    cx.table_line("newton"),
                    "a [force] scene (an extension or an aggregate) solves with its own Newton \
                     options (50 iterations, the line search): remove the [newton] table or \
                     --set newton.…",
                ));
            }
            let re = match (&self.remodel, &remodel) {
                (None, _) => false,
                (
                    Some(_),
                    Some(Remodel {
                        policy: RestPolicy::Refresh,
                        map: None,
                        ..
                    }),
                ) => true,
                (Some(r), _) => {
                    return Err(cx.at(
                        "remodel.policy",
                        &r.policy,
                        "an extension scene remodels with policy = \"refresh\", map = \"none\" only",
                    ));
                }
            };
            if let Some(v) = &g.grid_z {
                // a 3D aggregate: a lattice of (grid + 1) × (grid_y + 1) × (grid_z + 1) nodes
                let nz = cx.count("geometry.grid_z", v, 1)?;
                let policy = match (&self.remodel, &remodel) {
                    (None, _) => None,
                    (
                        Some(_),
                        Some(Remodel {
                            policy, map: None, ..
                        }),
                    ) => Some(*policy),
                    (Some(r), _) => {
                        return Err(cx.at(
                            "remodel.map",
                            &r.map,
                            "an aggregate remodels without a map (map = \"none\")",
                        ));
                    }
                };
                let lattice = [grid, grid_y.unwrap_or(grid), nz].map(|n| n.saturating_add(1));
                if lattice
                    .iter()
                    .try_fold(1usize, |a, &n| a.checked_mul(n))
                    .is_none_or(|n| n > 1 << 22)
                {
                    return Err(cx.at(
                        "geometry.grid_z",
                        v,
                        "the lattice has more than 2^22 nodes",
                    ));
                }
                return Ok(Scene::Aggregate(AggregateExtension {
                    lattice,
                    amplitude,
                    seed,
                    k: spec.nodal.branches[0].k,
                    force: cx.float("force.total", &f.total, |_| true, "a finite force")?,
                    steps: cx.count("force.steps", &f.steps, 1)?,
                    remodel: policy,
                    tol_q: DEFAULT_TOL_Q,
                    sliver: Default::default(),
                }));
            }
            return Ok(Scene::Extension(Extension {
                nx: grid,
                ny: grid_y.unwrap_or(grid),
                amplitude,
                seed,
                k: spec.nodal.branches[0].k,
                force: cx.float("force.total", &f.total, |_| true, "a finite force")?,
                steps: cx.count("force.steps", &f.steps, 1)?,
                remodel: re,
            }));
        }
        let l = match (&self.loading, &self.wound) {
            (Some(_), Some(w)) => {
                return Err(cx.at(
                    "wound",
                    &w.contract_steps,
                    "a scene has one of the tables [loading], [wound], [force]",
                ));
            }
            (None, None) => {
                return Err(cx.error(
                    "loading",
                    1,
                    "missing table [loading] (a stretch scene), [wound] (wound healing) or [force] (an extension)",
                ));
            }
            (None, Some(w)) => {
                if let Some(v) = &g.grid_y {
                    return Err(cx.at("geometry.grid_y", v, "a wound scene takes a square grid"));
                }
                let phases = [
                    ("wound.contract_steps", &w.contract_steps),
                    ("wound.ring_delay", &w.ring_delay),
                    ("wound.heal_steps", &w.heal_steps),
                ];
                for (key, v) in phases {
                    cx.count(key, v, 0)?;
                }
                steps_at_most(cx, &phases)?;
                let wound = wound::keys(cx, w)?;
                return Ok(Scene::Wound(WoundHealing {
                    grid,
                    amplitude,
                    seed,
                    spec,
                    contract_steps: cx.count("wound.contract_steps", &w.contract_steps, 0)?,
                    ablated_cells: wound.ablated_cells,
                    centre: wound.centre,
                    region: wound.region,
                    interior_stiffness: cx.float(
                        "wound.interior_stiffness",
                        &w.interior_stiffness,
                        |x| x >= 0.0,
                        "≥ 0",
                    )?,
                    ring_delay: cx.count("wound.ring_delay", &w.ring_delay, 0)?,
                    ring_factor: wound.ring_factor,
                    ring_schedule: wound.ring_schedule,
                    heal_steps: cx.count("wound.heal_steps", &w.heal_steps, 0)?,
                    clamped_rows: match &w.clamped_rows {
                        Some(rows) => cx.count("wound.clamped_rows", rows, 0)?,
                        None => 1,
                    },
                    remodel,
                    centres,
                    newton,
                    control: None,
                }));
            }
            (Some(l), None) => l,
        };
        let stretch = cx.float("loading.stretch", &l.stretch, |x| x > -1.0, "> −1")?;
        let steps = cx.count("loading.steps", &l.steps, 1)?;
        let hold_steps = match &l.hold_steps {
            Some(v) => cx.count("loading.hold_steps", v, 0)?,
            None => 0,
        };
        match &l.hold_steps {
            Some(h) => steps_at_most(
                cx,
                &[("loading.steps", &l.steps), ("loading.hold_steps", h)],
            )?,
            None => steps_at_most(cx, &[("loading.steps", &l.steps)])?,
        }
        let clamped = l.clamped.unwrap_or(false);
        let max_cuts = match &l.max_cuts {
            Some(v) => {
                let n = cx.count("loading.max_cuts", v, 0)?;
                u32::try_from(n)
                    .ok()
                    .filter(|&n| n <= MAX_CUTS_LIMIT)
                    .ok_or_else(|| {
                        cx.at(
                            "loading.max_cuts",
                            v,
                            format!(
                                "{n} is out of range (expected an integer in 0…{MAX_CUTS_LIMIT})"
                            ),
                        )
                    })?
            }
            None => DEFAULT_MAX_CUTS,
        };

        let surface = match &g.surface {
            None => Surface::Plane,
            Some(v) => match cx.choice("geometry.surface", v, SURFACES)? {
                0 => Surface::Plane,
                1 => Surface::HalfCylinder,
                _ => Surface::TiltedPlane {
                    angle: match &g.tilt {
                        Some(t) => cx.float(
                            "geometry.tilt",
                            t,
                            |x| x.abs() <= 2.0 * std::f64::consts::PI,
                            "an angle in radians, |a| ≤ 2π",
                        )?,
                        None => {
                            return Err(cx.at(
                                "geometry.surface",
                                v,
                                "a tilted plane needs geometry.tilt (radians)",
                            ));
                        }
                    },
                },
            },
        };
        Ok(Scene::Stretch(Stretch {
            surface,
            grid,
            grid_y,
            amplitude,
            seed,
            spec,
            stretch,
            steps,
            hold_steps,
            remodel,
            clamped,
            ends_held: l.ends_held.unwrap_or(false),
            newton,
            max_cuts,
            predictor: l.predictor.unwrap_or(true),
            centres,
        }))
    }
}

/// The steps of a protocol's phases (counts ≥ 0, checked) at most
/// [`MAX_STEPS`] in all; else an error naming the largest phase's key
/// (at its line) and the sum.
fn steps_at_most(
    cx: &Context<'_>,
    phases: &[(&str, &super::raw::I)],
) -> Result<(), SceneFileError> {
    let total = phases.iter().try_fold(0usize, |sum, (_, v)| {
        sum.checked_add(usize::try_from(*v.get_ref()).ok()?)
    });
    if total.is_some_and(|n| n <= MAX_STEPS) {
        return Ok(());
    }
    let Some(&(key, v)) = phases.iter().max_by_key(|(_, v)| *v.get_ref()) else {
        return Ok(());
    };
    let names: Vec<&str> = phases
        .iter()
        .map(|(k, _)| k.rsplit('.').next().unwrap_or(k))
        .collect();
    let what = match total {
        Some(n) => format!("= {n}"),
        None => "overflows".into(),
    };
    Err(cx.at(
        key,
        v,
        if names.len() == 1 {
            format!("{} steps: at most MAX_STEPS = {MAX_STEPS}", v.get_ref())
        } else {
            format!(
                "{} {what}: at most MAX_STEPS = {MAX_STEPS} steps in all",
                names.join(" + ")
            )
        },
    ))
}

impl File {
    /// Where the cell centres come from: `geometry.nodes` (a CSV file,
    /// relative to the scene file's folder) or `geometry.lattice`.
    fn centres(&self, cx: &Context<'_>) -> Result<Centres, SceneFileError> {
        let g = &self.geometry;
        match (&g.nodes, &g.lattice) {
            (Some(_), Some(l)) => Err(cx.at(
                "geometry.lattice",
                l,
                "a lattice and a file of cell centres (geometry.nodes) exclude each other",
            )),
            (Some(v), None) => {
                if let Some(s) = &g.surface
                    && s.get_ref() != "plane"
                {
                    return Err(cx.at(
                        "geometry.surface",
                        s,
                        "a file of cell centres is planar (a surface takes a grid)",
                    ));
                }
                let path = cx.dir.join(v.get_ref());
                // a device or a pipe (`/dev/zero`) would be read until memory
                // runs out, and a file far larger than the most centres a
                // scene takes holds too many: both refused unread
                if let Ok(meta) = std::fs::metadata(&path) {
                    if !meta.is_file() {
                        return Err(cx.at(
                            "geometry.nodes",
                            v,
                            format!("{} is not a regular file (a device, a pipe or a folder): name a CSV file of cell centres", path.display()),
                        ));
                    }
                    if meta.len() > MAX_NODES_FILE_BYTES {
                        return Err(cx.at(
                            "geometry.nodes",
                            v,
                            format!(
                                "{} has {:.1} GB, more than the {} GB a file of at most {MAX_GRID_NODES} centres needs",
                                path.display(),
                                meta.len() as f64 / 1e9,
                                MAX_NODES_FILE_BYTES / 1_000_000_000
                            ),
                        ));
                    }
                }
                let points = centres_from_csv(&path)
                    .map_err(|e| cx.at("geometry.nodes", v, e.to_string()))?;
                let path = std::fs::canonicalize(&path).unwrap_or(path);
                Ok(Centres::File {
                    path,
                    points: std::sync::Arc::new(points),
                })
            }
            (None, Some(l)) => Ok(if cx.choice("geometry.lattice", l, LATTICES)? {
                Centres::Hexagonal
            } else {
                Centres::Square
            }),
            (None, None) => Ok(Centres::Square),
        }
    }
}
