//! The built-in scenes by name: what `monolayer run NAME`, `template NAME`
//! and a sweep's base scene stand for, and how a scene argument is told
//! from a scene file.

use super::RunError;
use crate::pipeline::Remodel;
use crate::remodel::{MapNetworks, MapVariant, Regularisation, RestPolicy};
use crate::scenes::Scene;
use crate::scenes::aggregate::AggregateExtension;
use crate::scenes::extension::Extension;
use crate::scenes::pull::S3Material;
use crate::scenes::stretch::Stretch;
use crate::scenes::wound::WoundHealing;
use std::path::Path;

/// The built-in scenes: name and what it is.
pub const SCENES: &[(&str, &str)] = &[
    (
        "s7",
        "S7 wound healing: 81 cells, contract 50 steps, ablate 5 cells, ring ε_c ×5 12 steps later; remodelled, split EPM (default)",
    ),
    (
        "s7-full",
        "S7 remodelled with the full Equilibrium-Preserving Map (the ring tension smeared into the nodal network)",
    ),
    ("s7-fixed", "S7 on a fixed topology (no remodelling)"),
    (
        "s1",
        "S1 cell-centred extension: 45 nodes, end force ramped over 80 steps, frozen topology",
    ),
    (
        "s1-remodel",
        "S1 on a Delaunay-updated topology (new bars stress-free)",
    ),
    (
        "s7-large",
        "S7 on the 20×20 grid (361 cells, 7 ablated), fixed topology",
    ),
    (
        "s7-large-remodel",
        "S7 on the 20×20 grid (361 cells, 7 ablated), remodelled, split EPM",
    ),
    (
        "s5",
        "S5 hybrid stretch: 81 cells, k_D = 10 k_V, λ_A = 5 max(k), 30 % in 60 steps, fixed topology",
    ),
    (
        "s5-remodel",
        "S5 on a Delaunay-updated topology with the full Equilibrium-Preserving Map (no areas)",
    ),
    (
        "s5-split",
        "S5 on a Delaunay-updated topology with the split Equilibrium-Preserving Map (no areas)",
    ),
    (
        "s6",
        "S6 ξ-relaxation: 30 % in one step, k_D = k_V = 0.5, boundary vertices relaxed, λ_ξ = 1e-4",
    ),
    (
        "s8",
        "S8 stress relaxation of the hybrid network (power-law and double-branched bars), held 60 s",
    ),
    (
        "relax",
        "A held hybrid patch with active bars (γ = 0.5, ε_c = 0): the reaction relaxes to zero",
    ),
    (
        "s3",
        "S3 flat cell-centred monolayer (11×10), M1 elastic k = 0.8, pulled to u_x = 20, remodelled with relaxation (refresh)",
    ),
    (
        "s3-keep",
        "S3 with M1, remodelled without relaxation (new bars keep L = L_0)",
    ),
    (
        "s3-active",
        "S3 with M2 (active, γ = 0.01), refresh, then held 300 steps: the reaction relaxes towards zero",
    ),
    (
        "s2",
        "S2 3D cell aggregate: 225 nodes (9×5×5 lattice), end force ramped over 80 steps, frozen tetrahedralisation",
    ),
    (
        "s2-remodel",
        "S2 on a Delaunay-updated tetrahedralisation (new bars stress-free)",
    ),
    (
        "s4",
        "S4 curved monolayer: S3 on a half-cylinder (MLLE triangulation, soft modes penalised), M1, remodelled with relaxation (refresh)",
    ),
    (
        "s4-keep",
        "S4 with M1, remodelled without relaxation (new bars keep L = L_0)",
    ),
    ("s4-frozen", "S4 with M1 on a frozen topology"),
    (
        "s4-active",
        "S4 with M2 (active, γ = 0.01), refresh, then held 300 steps",
    ),
    (
        "s5-cylinder",
        "S5's hybrid stretch on a half-cylinder (vertex bars and cell areas in 3D; beyond the source)",
    ),
];

/// The built-in scenes and those of the kinds registered in this process
/// ([`crate::scenes::kind::register`]): name and what it is.
pub fn all_scenes() -> Vec<(&'static str, &'static str)> {
    let registered = crate::scenes::kind::registered();
    let theirs = registered.iter().flat_map(|k| k.scenes().iter().copied());
    SCENES.iter().copied().chain(theirs).collect()
}

/// The scene `monolayer run` runs when none is named.
pub const DEFAULT_SCENE: &str = "s7";

/// The built-in scene a name stands for, of any kind (a registered kind's
/// too).
pub fn builtin(name: &str) -> Option<Scene> {
    // the wound ring's vertex network has near-mechanisms: its maps are
    // regularised (docs/STABILITY.md, "The map's regularisation")
    let wound_remodel = |networks| {
        Some(Remodel {
            policy: RestPolicy::Refresh,
            map: Some((networks, MapVariant::Regularised(Regularisation::WOUND))),
            scope: Default::default(),
        })
    };
    let wound = match name {
        "s7" => Some(WoundHealing::s7(10, 5, wound_remodel(MapNetworks::Split))),
        "s7-full" => Some(WoundHealing::s7(10, 5, wound_remodel(MapNetworks::Full))),
        "s7-fixed" => Some(WoundHealing::s7(10, 5, None)),
        "s7-large" => Some(WoundHealing::s7(20, 7, None)),
        "s7-large-remodel" => Some(WoundHealing::s7(20, 7, wound_remodel(MapNetworks::Split))),
        _ => None,
    };
    match (wound, name) {
        (Some(w), _) => Some(Scene::Wound(w)),
        (None, "s1") => Some(Scene::Extension(Extension::s1(false))),
        (None, "s1-remodel") => Some(Scene::Extension(Extension::s1(true))),
        (None, "s2") => Some(Scene::Aggregate(AggregateExtension::s2(false))),
        (None, "s2-remodel") => Some(Scene::Aggregate(AggregateExtension::s2(true))),
        _ => scene(name).map(Scene::Stretch).or_else(|| {
            let kinds = crate::scenes::kind::registered();
            kinds.iter().find_map(|k| k.scene(name)).map(Scene::Custom)
        }),
    }
}

/// The scene file of the built-in scene `name` (`None`: no such scene):
/// what `monolayer template` prints, headed by the scene's description.
pub fn template(name: &str) -> Option<Result<String, crate::scene_file::TemplateError>> {
    let scene = builtin(name)?;
    let what = all_scenes()
        .into_iter()
        .find(|s| s.0 == name)
        .map_or("", |s| s.1);
    Some(crate::scene_file::template(
        &scene,
        &format!("{name}: {what}\nWritten by `monolayer template {name}`."),
    ))
}

/// The built-in scene `name` with keys overridden (`--set`, `--seed`): its
/// scene file edited and parsed back; errors name the override or the line
/// of `monolayer template NAME`.
pub fn builtin_with(
    name: &str,
    overrides: &[crate::scene_file::Override],
) -> Result<Scene, Box<dyn std::error::Error + Send + Sync>> {
    let unknown = || RunError::UnknownScene(name.to_string());
    if overrides.is_empty() {
        return Ok(builtin(name).ok_or_else(unknown)?);
    }
    let text = template(name).ok_or_else(unknown)??;
    Ok(crate::scene_file::parse_with(
        &text,
        &format!("scene {name} (`monolayer template {name}`)"),
        overrides,
    )?)
}

/// Whether the scene argument `arg` names a scene file rather than a
/// built-in scene: a name ending in `.toml` or holding a path separator
/// always does; a built-in scene's name never does — a file `s7` in the
/// working directory does not replace the scene s7 (`./s7` is the file);
/// any other name does when `exists` (there is such a file).
pub fn names_scene_file(arg: &str, exists: impl FnOnce() -> bool) -> bool {
    if arg.ends_with(".toml") || arg.contains('/') || arg.contains(std::path::MAIN_SEPARATOR) {
        return true;
    }
    builtin(arg).is_none() && exists()
}

/// The scene `arg` names, with its label, `overrides` applied: a scene
/// file ([`names_scene_file`]; labelled by its stem), else a built-in
/// scene — as `monolayer run ARG` reads it.
pub fn scene_of(
    arg: &str,
    overrides: &[crate::scene_file::Override],
) -> Result<(String, Scene), Box<dyn std::error::Error + Send + Sync>> {
    let path = Path::new(arg);
    if names_scene_file(arg, || path.is_file()) {
        let label = path
            .file_stem()
            .map_or(arg.into(), |s| s.to_string_lossy().into_owned());
        Ok((label, crate::scene_file::load_with(path, overrides)?))
    } else {
        Ok((arg.to_string(), builtin_with(arg, overrides)?))
    }
}

/// The stretch scene a name stands for (`None` for other kinds).
pub fn scene(name: &str) -> Option<Stretch> {
    let remodel = |networks| {
        Some(Remodel {
            policy: RestPolicy::Refresh,
            map: Some((networks, MapVariant::Consistent)),
            scope: Default::default(),
        })
    };
    Some(match name {
        "s5" => Stretch::s5(1.0, 0.1, 5.0),
        "s5-remodel" => Stretch {
            remodel: remodel(MapNetworks::Full),
            ..Stretch::s5(1.0, 0.1, 0.0)
        },
        "s5-split" => Stretch {
            remodel: remodel(MapNetworks::Split),
            ..Stretch::s5(1.0, 0.1, 0.0)
        },
        "s6" => Stretch::s6(0.5, Some(1e-4)),
        "s8" => Stretch::s8_hybrid(240),
        "relax" => Stretch::held_active(0.5, 0.0, 30),
        "s3" => Stretch::s3(S3Material::Elastic, Some(RestPolicy::Refresh)),
        "s3-keep" => Stretch::s3(S3Material::Elastic, Some(RestPolicy::Keep)),
        "s3-active" => Stretch::s3(S3Material::Active, Some(RestPolicy::Refresh)),
        "s4" => Stretch::s4(S3Material::Elastic, Some(RestPolicy::Refresh)),
        "s4-keep" => Stretch::s4(S3Material::Elastic, Some(RestPolicy::Keep)),
        "s4-frozen" => Stretch::s4(S3Material::Elastic, None),
        "s4-active" => Stretch::s4(S3Material::Active, Some(RestPolicy::Refresh)),
        "s5-cylinder" => Stretch::s5_cylinder(),
        _ => return None,
    })
}
