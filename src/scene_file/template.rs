//! A scene as a scene file: what `monolayer template` prints, and how a
//! built-in scene takes `--set` overrides (its file is edited and parsed
//! back). Every key of the scene's kind is written, with its meaning, unit
//! and range as comments from [`super::keys`]; [`super::parse`] of the text
//! gives the scene back (a test checks it for every built-in scene).

use super::convert::{
    AREA_TRANSFERS, CRITERIA, MAPS, POLICIES, PRIORS, REGULARISATIONS, RELAXED, REMODEL_EVENTS,
    relaxed_of,
};
use super::keys::{Key, find, keys};
use crate::pipeline::Remodel;
use crate::remodel::{Criterion, MapScope, MapVariant, Prior, Regularisation, RestPolicy};
use crate::scenes::Scene;
use crate::scenes::kind::TemplateWriter;
use crate::solver::{Armijo, ForceScale, NewtonOptions};
use crate::tissue::points::Centres;
use crate::tissue::{Branch, Network, TissueSpec};
use monolayer_elements::law::Material;

/// Why a scene has no scene file: a parameter the format does not have.
#[derive(Debug, thiserror::Error)]
#[error("the scene cannot be written as a scene file: {0}")]
pub struct TemplateError(pub String);

/// The scene file of `scene`, headed by the comment lines of `header`.
pub fn template(scene: &Scene, header: &str) -> Result<String, TemplateError> {
    let mut w = Writer {
        keys: keys(),
        text: String::new(),
        current: String::new(),
    };
    for line in header.lines() {
        w.text += &format!("# {line}\n");
    }
    w.text += "# Every key with its meaning, [unit] and accepted values; `monolayer keys` \
               documents them all.\n";
    scene.kind().write_template(&mut w).map_err(TemplateError)?;
    Ok(w.text)
}

/// The name of `value` in a table of the parser.
fn name_of<T: PartialEq>(names: &[(&'static str, T)], value: &T) -> &'static str {
    names
        .iter()
        .find(|(_, v)| v == value)
        .map_or("?", |(n, _)| n)
}

struct Writer {
    keys: Vec<Key>,
    text: String,
    /// The table being written (`tissue.nodal` in a branch).
    current: String,
}

impl Writer {
    fn branch(&mut self, network: &str, branch: &Branch) {
        self.text += &format!("\n[[tissue.{network}]]\n");
        self.current = format!("tissue.{network}");
        let law = |w: &mut Self, name| w.string("law", name);
        match branch.material {
            Material::Dashpot { eta } => {
                law(self, "dashpot");
                self.float("eta", eta);
                return;
            }
            _ => self.float("k", branch.k),
        }
        match branch.material {
            Material::Elastic => law(self, "elastic"),
            Material::Active { gamma, eps_c } => {
                law(self, "active");
                self.float("gamma", gamma);
                self.float("eps_c", eps_c);
            }
            Material::PowerLaw { gamma, eps_c, n } => {
                law(self, "power");
                self.float("gamma", gamma);
                self.float("eps_c", eps_c);
                self.float("n", n);
            }
            Material::Maxwell { eta } => {
                law(self, "maxwell");
                self.float("eta", eta);
            }
            Material::Dashpot { .. } => {}
        }
    }

    /// `name = value` with the key's documentation as a comment.
    fn line(&mut self, name: &str, value: String, commented: bool) {
        let table = self.current.clone();
        let doc = find(&self.keys, &table, name).map(|i| &self.keys[i]);
        let assignment = format!("{}{name} = {value}", if commented { "# " } else { "" });
        match doc {
            Some(k) => {
                let unit = if k.unit.is_empty() {
                    String::new()
                } else {
                    format!(" [{}]", k.unit)
                };
                self.text += &format!("{assignment:<28} # {}{unit}; {}\n", k.meaning, k.range);
            }
            None => self.text += &format!("{assignment}\n"),
        }
    }
}

impl TemplateWriter for Writer {
    fn table(&mut self, table: &str) {
        self.text += &format!("\n[{table}]\n");
        self.current = table.to_string();
    }

    fn float(&mut self, name: &str, x: f64) {
        // `{:?}` is the shortest text that reads back as the same f64
        self.line(name, format!("{x:?}"), false);
    }

    fn int(&mut self, name: &str, n: usize) {
        self.line(name, n.to_string(), false);
    }

    fn bool(&mut self, name: &str, b: bool) {
        self.line(name, b.to_string(), false);
    }

    fn string(&mut self, name: &str, s: &str) {
        self.line(name, format!("\"{s}\""), false);
    }

    fn literal(&mut self, name: &str, value: &str) {
        self.line(name, value.to_string(), false);
    }

    /// The keys of the cell centres: a file's path, or the grid's size,
    /// lattice and perturbation.
    fn centres(
        &mut self,
        centres: &Centres,
        grid: usize,
        grid_y: Option<Option<usize>>,
        amplitude: f64,
        seed: u64,
    ) -> Result<(), String> {
        if let Centres::File { path, .. } = centres {
            let path = path
                .to_str()
                .ok_or_else(|| format!("the path {} is not UTF-8", path.display()))?;
            let quoted = toml::Value::String(path.to_string()).to_string();
            self.line("nodes", quoted, false);
            return Ok(());
        }
        self.int("grid", grid);
        match grid_y {
            Some(Some(n)) => self.int("grid_y", n),
            Some(None) => self.line("grid_y", grid.to_string(), true),
            None => {}
        }
        self.float("amplitude", amplitude);
        self.int("seed", seed as usize);
        let hexagonal = matches!(centres, Centres::Hexagonal);
        self.string("lattice", if hexagonal { "hexagonal" } else { "square" });
        Ok(())
    }

    fn tissue(&mut self, spec: &TissueSpec) -> Result<(), String> {
        let d = TissueSpec::default();
        let differs = |what: &str| Err(format!("{what} is not a key of a file"));
        if spec.embedding_neighbours != d.embedding_neighbours {
            return differs("the embedding's neighbour count");
        }
        if spec.embedding_normalisation != d.embedding_normalisation {
            return differs("the embedding's normalisation");
        }
        if spec.mode_penalty != d.mode_penalty {
            return differs("the soft-mode penalty");
        }
        if spec.wound != d.wound {
            return differs("a wound of the tissue");
        }
        let relaxed = RELAXED
            .iter()
            .find(|(_, i)| relaxed_of(*i) == spec.relaxed)
            .map(|(n, _)| *n)
            .ok_or_else(|| "relaxed vertices named one by one".to_string())?;
        self.table("tissue");
        self.float("area_penalty", spec.area_penalty);
        self.float("xi_penalty", spec.xi_penalty);
        self.string("relaxed", relaxed);
        self.float("tol_r", spec.tol_r);
        self.float("dt", spec.dt);
        self.float("theta", spec.theta);
        self.float("vertex_prestrain", spec.vertex_prestrain);
        self.float("flip_hysteresis", spec.flip_hysteresis);
        self.string(
            "remodel_events",
            name_of(REMODEL_EVENTS, &spec.remodel_events),
        );
        self.string(
            "area_transfer",
            name_of(AREA_TRANSFERS, &spec.area_transfer),
        );
        self.bool("xi_bound", spec.xi_bound);
        self.bool("fail_on_inversion", spec.fail_on_inversion);
        for (name, network) in [("nodal", &spec.nodal), ("vertex", &spec.vertex)] {
            for b in &network.branches {
                self.branch(name, b);
            }
        }
        Ok(())
    }

    /// The tissue of a cell-centred scene: one elastic nodal branch.
    fn cell_centred(&mut self, k: f64) {
        self.table("tissue");
        self.branch("nodal", &Network::elastic(k).branches[0]);
    }

    fn remodel(&mut self, remodel: Option<&Remodel>) {
        let Some(r) = remodel else {
            self.text += "\n# [remodel]: absent, a fixed topology\n";
            return;
        };
        self.table("remodel");
        self.string("policy", name_of(POLICIES, &r.policy));
        // a regularised map is its consistent map plus the regularisation
        let (map, regularisation) = match r.map {
            Some((networks, MapVariant::Regularised(r))) => {
                (Some((networks, MapVariant::Consistent)), Some(r))
            }
            map => (map, None),
        };
        self.string("map", name_of(MAPS, &map));
        match regularisation {
            None if map.is_some_and(|(_, v)| v == MapVariant::Consistent) => {
                self.string("regularisation", "none")
            }
            None => {}
            Some(Regularisation { prior, criterion }) => {
                let name = |c: &Criterion| std::mem::discriminant(c);
                let found = REGULARISATIONS
                    .iter()
                    .find(|(_, c)| c.as_ref().map(name) == Some(name(&criterion)))
                    .map_or("?", |(n, _)| n);
                self.string("regularisation", found);
                // at their defaults, commented: a `--set` of another
                // criterion then leaves no key that does not apply
                if let Criterion::Discrepancy(tau) = criterion {
                    let default = tau == Criterion::DEFAULT_FACTOR;
                    self.line("discrepancy", format!("{tau:?}"), default);
                }
                let quoted = format!("\"{}\"", name_of(PRIORS, &prior));
                self.line("prior", quoted, prior == Prior::Forces);
            }
        }
        // a global map (the default) writes no key
        if let MapScope::Local { rings } = r.scope {
            self.string("map_scope", "local");
            self.int("map_rings", rings);
        }
    }

    fn rest_policy(&mut self, policy: &RestPolicy) {
        self.string("policy", name_of(POLICIES, policy));
    }

    fn newton(&mut self, n: &NewtonOptions) {
        let t = &n.tolerances;
        self.table("newton");
        let criterion = (t.residual.is_some(), t.step.is_some());
        self.string("criterion", name_of(CRITERIA, &criterion));
        self.float("residual_tol", t.residual.unwrap_or(1e-10));
        self.float("step_tol", t.step.unwrap_or(1e-10));
        match t.force_scale {
            ForceScale::Fixed(f) => {
                self.float("force_scale", f);
                self.bool("relative", false);
            }
            ForceScale::Gross => {
                self.line("force_scale", "1.0".into(), true);
                self.bool("relative", true);
            }
        }
        self.float("length_scale", t.length_scale);
        self.int("max_iterations", n.max_iterations);
        match n.line_search {
            Some(Armijo { c, min_step }) => {
                self.bool("line_search", true);
                self.float("armijo", c);
                self.float("min_step", min_step);
            }
            None => self.bool("line_search", false),
        }
        match n.keep_factorization {
            Some(f) => self.float("keep_factorization", f),
            None => self.line("keep_factorization", "0.5".into(), true),
        }
        match n.keep_factorization_from {
            0 => self.line("keep_factorization_from", "5000".into(), true),
            k => self.int("keep_factorization_from", k),
        }
        match n.trust_region {
            Some(_) => self.bool("trust_region", true),
            None => self.line("trust_region", "true".into(), true),
        }
    }
}
