//! The conversions of the tables every scene kind shares — `[remodel]`, a
//! branch of `[[tissue.nodal]]` / `[[tissue.vertex]]` (its law), `[newton]`
//! — apart from the conversion of the file as a whole.

use super::{
    CRITERIA, DEFAULT_DISCREPANCY, LAWS, LawName, MAPS, POLICIES, PRIORS, REGULARISATIONS, SCOPES,
};
use crate::pipeline::Remodel;
use crate::remodel::{Criterion, MapScope, MapVariant, Prior, Regularisation};
use crate::scene_file::SceneFileError;
use crate::scene_file::context::Context;
use crate::scene_file::raw::{BranchRaw, F, NewtonRaw, RemodelRaw};
use crate::solver::{Armijo, ForceScale, NewtonOptions, Tolerances, TrustRegion};
use crate::tissue::Branch;
use monolayer_elements::law::{LawError, Material};
use toml::Spanned;

impl RemodelRaw {
    pub(super) fn remodel(&self, cx: &Context<'_>) -> Result<Remodel, SceneFileError> {
        let mut map = cx.choice("remodel.map", &self.map, MAPS)?;
        let criterion = match &self.regularisation {
            Some(r) => cx.choice("remodel.regularisation", r, REGULARISATIONS)?,
            None => None,
        };
        let factor = cx.float_or(
            "remodel.discrepancy",
            &self.discrepancy,
            DEFAULT_DISCREPANCY,
            |x| x > 1.0,
            "a factor > 1",
        )?;
        // the keys that refine a regularisation need one
        let discrepancy = matches!(criterion, Some(Criterion::Discrepancy(_)));
        if let (Some(v), false) = (&self.discrepancy, discrepancy) {
            return Err(cx.at(
                "remodel.discrepancy",
                v,
                "applies with regularisation = \"discrepancy\" only",
            ));
        }
        if let (Some(v), None) = (&self.prior, criterion) {
            return Err(cx.at(
                "remodel.prior",
                v,
                "applies with a regularisation (l-curve, discrepancy) only",
            ));
        }
        let prior = match &self.prior {
            Some(p) => cx.choice("remodel.prior", p, PRIORS)?,
            None => Prior::Forces,
        };
        if let Some(criterion) = criterion {
            let criterion = match criterion {
                Criterion::Discrepancy(_) => Criterion::Discrepancy(factor),
                c => c,
            };
            match &mut map {
                Some((_, variant @ MapVariant::Consistent)) => {
                    *variant = MapVariant::Regularised(Regularisation { prior, criterion })
                }
                _ => {
                    return Err(cx.at(
                        "remodel.regularisation",
                        self.regularisation.as_ref().unwrap_or(&self.map),
                        "regularises the consistent maps (full, split, split-balanced) only",
                    ));
                }
            }
        }
        let scope = match &self.map_scope {
            Some(v) => cx.choice("remodel.map_scope", v, SCOPES)?,
            None => MapScope::Global,
        };
        let scope = match (scope, &self.map_rings) {
            (MapScope::Local { .. }, Some(v)) => MapScope::Local {
                rings: cx.count("remodel.map_rings", v, 1)?,
            },
            (MapScope::Global, Some(v)) => {
                return Err(cx.at(
                    "remodel.map_rings",
                    v,
                    "applies with map_scope = \"local\" only",
                ));
            }
            (scope, None) => scope,
        };
        if let (Some(v), MapScope::Local { .. }, None) = (&self.map_scope, scope, map) {
            return Err(cx.at(
                "remodel.map_scope",
                v,
                "a local map needs a map: set remodel.map (full, split, …) or leave map_scope out",
            ));
        }
        Ok(Remodel {
            policy: cx.choice("remodel.policy", &self.policy, POLICIES)?,
            map,
            scope,
        })
    }
}

impl BranchRaw {
    pub(super) fn branch(
        &self,
        cx: &Context<'_>,
        key: &str,
        theta: f64,
        dt: f64,
    ) -> Result<Branch, SceneFileError> {
        let law_key = format!("{key}.law");
        let law = cx.choice(&law_key, &self.law, LAWS)?;
        let given = [
            ("gamma", &self.gamma),
            ("eps_c", &self.eps_c),
            ("n", &self.n),
            ("eta", &self.eta),
        ];
        let takes = law.parameters();
        for (name, value) in &given {
            match (takes.contains(name), value) {
                (false, Some(v)) => {
                    return Err(cx.at(
                        &format!("{key}.{name}"),
                        v,
                        format!("the {} law takes no parameter `{name}`", self.law.get_ref()),
                    ));
                }
                (true, None) => {
                    return Err(cx.at(
                        &format!("{key}.{name}"),
                        &self.law,
                        format!(
                            "the {} law needs the parameter `{name}` (missing)",
                            self.law.get_ref()
                        ),
                    ));
                }
                _ => {}
            }
        }
        let k = match (&self.k, law) {
            (Some(k), LawName::Dashpot) => {
                return Err(cx.at(
                    &format!("{key}.k"),
                    k,
                    "the dashpot law takes no stiffness `k` (its viscosity is `eta`)",
                ));
            }
            (None, LawName::Dashpot) => 0.0,
            (Some(k), _) => cx.float(&format!("{key}.k"), k, |x| x >= 0.0, "≥ 0")?,
            (None, _) => {
                return Err(cx.at(
                    &format!("{key}.k"),
                    &self.law,
                    format!(
                        "the {} law needs the stiffness `k` (missing)",
                        self.law.get_ref()
                    ),
                ));
            }
        };
        let p = |v: &Option<F>| v.as_ref().map_or(f64::NAN, |v| *v.get_ref());
        let material = match law {
            LawName::Elastic => Material::Elastic,
            LawName::Active => Material::Active {
                gamma: p(&self.gamma),
                eps_c: p(&self.eps_c),
            },
            LawName::Power => Material::PowerLaw {
                gamma: p(&self.gamma),
                eps_c: p(&self.eps_c),
                n: p(&self.n),
            },
            LawName::Maxwell => Material::Maxwell { eta: p(&self.eta) },
            LawName::Dashpot => Material::Dashpot { eta: p(&self.eta) },
        };
        // validates every parameter as the tissue builder will (rest 1 is a
        // probe)
        if let Err(e) = material.law(k, 1.0, theta, dt) {
            let parameter = match &e {
                LawError::Invalid { parameter, .. } => *parameter,
                LawError::LocalSolve { .. } => "law",
            };
            let (name, span) = match parameter {
                "gamma" => ("gamma", self.gamma.as_ref().map(Spanned::span)),
                "eps_c" => ("eps_c", self.eps_c.as_ref().map(Spanned::span)),
                "n" => ("n", self.n.as_ref().map(Spanned::span)),
                "eta" => ("eta", self.eta.as_ref().map(Spanned::span)),
                "k" => ("k", self.k.as_ref().map(Spanned::span)),
                _ => ("law", None),
            };
            let span = span.unwrap_or_else(|| self.law.span());
            return Err(cx.error(
                &format!("{key}.{name}"),
                cx.line_of(span.start),
                e.to_string(),
            ));
        }
        Ok(Branch { k, material })
    }
}

impl NewtonRaw {
    pub(super) fn options(&self, cx: &Context<'_>) -> Result<NewtonOptions, SceneFileError> {
        let d = NewtonOptions::source();
        let t = d.tolerances;
        let positive = |x: f64| x > 0.0;
        let armijo = Armijo::default();
        let residual_tol = cx.float_or(
            "newton.residual_tol",
            &self.residual_tol,
            t.residual.unwrap_or(1e-10),
            positive,
            "> 0",
        )?;
        let step_tol = cx.float_or(
            "newton.step_tol",
            &self.step_tol,
            t.step.unwrap_or(1e-10),
            positive,
            "> 0",
        )?;
        let (residual, step) = match &self.criterion {
            None => (true, true),
            Some(c) => cx.choice("newton.criterion", c, CRITERIA)?,
        };
        let force_scale = match (self.relative, &self.force_scale) {
            (Some(true), Some(v)) => {
                return Err(cx.at(
                    "newton.force_scale",
                    v,
                    "a fixed force scale and `relative = true` exclude each other",
                ));
            }
            (Some(true), None) => ForceScale::Gross,
            (_, v) => {
                ForceScale::Fixed(cx.float_or("newton.force_scale", v, 1.0, positive, "> 0")?)
            }
        };
        Ok(NewtonOptions {
            tolerances: Tolerances {
                residual: residual.then_some(residual_tol),
                force_scale,
                step: step.then_some(step_tol),
                length_scale: cx.float_or(
                    "newton.length_scale",
                    &self.length_scale,
                    t.length_scale,
                    positive,
                    "> 0",
                )?,
            },
            max_iterations: match &self.max_iterations {
                Some(v) => cx.count("newton.max_iterations", v, 1)?,
                None => d.max_iterations,
            },
            line_search: if self.line_search.unwrap_or(true) {
                Some(Armijo {
                    c: cx.float_or(
                        "newton.armijo",
                        &self.armijo,
                        armijo.c,
                        |x| x > 0.0 && x < 1.0,
                        "in (0, 1)",
                    )?,
                    min_step: cx.float_or(
                        "newton.min_step",
                        &self.min_step,
                        armijo.min_step,
                        |x| x > 0.0 && x <= 1.0,
                        "in (0, 1]",
                    )?,
                })
            } else {
                None
            },
            keep_factorization: self
                .keep_factorization
                .as_ref()
                .map(|v| {
                    cx.float(
                        "newton.keep_factorization",
                        v,
                        |x| x > 0.0 && x < 1.0,
                        "in (0, 1)",
                    )
                })
                .transpose()?,
            keep_factorization_from: match &self.keep_factorization_from {
                Some(v) => cx.count("newton.keep_factorization_from", v, 0)?,
                None => 0,
            },
            trust_region: self
                .trust_region
                .unwrap_or(false)
                .then(TrustRegion::default),
        })
    }
}
