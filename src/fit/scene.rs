//! A scene as a model to fit: its run at given values of scene keys, the
//! column's series and its exact derivatives from the forward
//! sensitivities ([`crate::sensitivity::sensitivities`]).
//!
//! The scene is held as its scene file ([`crate::scene_file::template`]);
//! each evaluation parses it with the fitted keys overridden (as
//! `--set key=value` would, the values written exactly), so the fitted
//! scene file is the same text with the fitted values, and it loads and
//! runs as any other.

use super::{Curve, FitError, Forward};
use crate::scene_file::{Override, parse_with, template};
use crate::scenes::Scene;
use crate::sensitivity::{parse_keys, sensitivities};

/// A stretch scene in the plane (S5, S8, a file of such) and the column
/// fitted.
#[derive(Clone, Debug)]
pub struct SceneForward {
    /// The scene as it stands (the starts of a fit without them).
    scene: Scene,
    /// Its scene file.
    text: String,
    /// The column fitted.
    column: String,
}

/// The columns a stretch scene's sensitivities differentiate.
fn differentiated(column: &str) -> bool {
    column == "reaction" || column.starts_with("energy_")
}

impl SceneForward {
    /// `scene` fitted on `column`: an error if the scene's kind or the
    /// column has no sensitivities.
    pub fn new(scene: &Scene, column: &str) -> Result<Self, FitError> {
        let Scene::Stretch(s) = scene else {
            return Err(FitError::Model(
                "fits run on the stretch scenes in the plane (s5, s8 and scene files of a \
                 [loading] stretch): their sensitivities are exact; other kinds have none yet \
                 (docs/SENSITIVITY.md)"
                    .into(),
            ));
        };
        if !s.surface.is_plane() {
            return Err(FitError::Model(
                "a stretch on a surface has no sensitivities: fit it in the plane \
                 (geometry.surface = \"plane\")"
                    .into(),
            ));
        }
        if s.remodel.is_some() {
            return Err(FitError::Model(
                "the scene remodels its topology, where sensitivities stop (docs/SENSITIVITY.md): \
                 fit it on a fixed topology (no [remodel] table)"
                    .into(),
            ));
        }
        if !differentiated(column) {
            return Err(FitError::Column(format!(
                "`{column}` is not a column a stretch scene's sensitivities differentiate: fit \
                 `reaction` or an energy (`energy_nodal`, `energy_vertex`, `energy_area`, …)"
            )));
        }
        let text =
            template(scene, "the scene of a fit").map_err(|e| FitError::Model(e.to_string()))?;
        Ok(Self {
            scene: scene.clone(),
            text,
            column: column.to_string(),
        })
    }

    /// The scene with `keys` set to `values`.
    pub fn scene_at(&self, keys: &[String], values: &[f64]) -> Result<Scene, FitError> {
        let overrides: Vec<Override> = keys
            .iter()
            .zip(values)
            .map(|(k, v)| Override::parse(&format!("{k}={v:?}")).map_err(FitError::Bounds))
            .collect::<Result<_, _>>()?;
        let scene = parse_with(&self.text, "the fitted scene", &overrides)
            .map_err(|e| FitError::Model(e.to_string()))?;
        scene.validate().map_err(|e| {
            FitError::Model(format!(
                "the scene at {}: {e}",
                super::describe(keys, values)
            ))
        })?;
        Ok(scene)
    }

    /// The scene file with `keys` set to `values`, headed by `header`.
    pub fn scene_file(
        &self,
        keys: &[String],
        values: &[f64],
        header: &str,
    ) -> Result<String, FitError> {
        template(&self.scene_at(keys, values)?, header).map_err(|e| FitError::Model(e.to_string()))
    }
}

impl Forward for SceneForward {
    fn value(&self, key: &str) -> Result<f64, FitError> {
        let Scene::Stretch(s) = &self.scene else {
            unreachable!("checked in new")
        };
        if key.starts_with("set[") {
            return Err(FitError::Bounds(format!(
                "`{key}` is a user's set, not a scene key: a fit sets scene keys \
                 (tissue.nodal[B].k|gamma|eps_c|n, tissue.vertex[B].…, tissue.area_penalty)"
            )));
        }
        let spec = parse_keys(key, Some(&s.spec)).map_err(FitError::Bounds)?;
        Ok(spec[0].value)
    }

    fn curve(&mut self, keys: &[String], values: &[f64]) -> Result<Curve, FitError> {
        for k in keys {
            self.value(k)?;
        }
        let scene = self.scene_at(keys, values)?;
        let Scene::Stretch(s) = &scene else {
            unreachable!("a stretch's file is a stretch")
        };
        let dt = s.spec.dt;
        let at = || super::describe(keys, values);
        let table = sensitivities(&scene, &keys.join(","), &mut ())
            .map_err(|e| FitError::Model(format!("the run at {}: {e}", at())))?;
        if let Some(why) = &table.stopped {
            return Err(FitError::Model(format!(
                "the run at {}: the sensitivities stopped ({why})",
                at()
            )));
        }
        let values = table.values(&self.column).ok_or_else(|| {
            FitError::Column(format!(
                "the scene's runs have no column `{}`: its columns are {}",
                self.column,
                table.columns.join(", ")
            ))
        })?;
        let derivatives = keys
            .iter()
            .map(|k| {
                table
                    .series(k, &self.column)
                    .and_then(|d| d.into_iter().collect::<Option<Vec<f64>>>())
                    .ok_or_else(|| FitError::Model(format!("no derivative in `{k}` computed")))
            })
            .collect::<Result<_, _>>()?;
        Ok(Curve {
            times: table.rows.iter().map(|r| r.step as f64 * dt).collect(),
            values,
            derivatives,
        })
    }
}
