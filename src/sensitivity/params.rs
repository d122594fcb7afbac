//! Which elements a parameter key sets: scene keys mapped to element sets
//! and the name their elements read the parameter by.
//!
//! | key | sets | element parameter |
//! |---|---|---|
//! | `tissue.nodal[b].k` (`gamma`, `eps_c`, `n`) | the nodal bars of branch `b` | the law's `k` (`gamma`, `eps_c`, `n`) |
//! | `tissue.vertex[b].k` (…) | the vertex bars of branch `b` | the same |
//! | `tissue.area_penalty` | the cell areas | `area_penalty` (`λ_A`) |
//! | `set[NAME].P` | a user's set named `NAME` (hooks) | its element's `P` |
//!
//! The elements' fields are taken proportional to the key's value (an
//! ablated bar's `k × 0.1` keeps its factor; [`monolayer_elements::Param`]).

use crate::tissue::{TissueSpec, sets};
use monolayer_elements::law::Material;

/// The element sets a parameter applies to, by name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SetSelector(pub Vec<String>);

impl SetSelector {
    /// Whether the set named `set` carries the parameter.
    pub fn selects(&self, set: &str) -> bool {
        self.0.iter().any(|s| s == set)
    }

    /// The sets, for an error.
    pub fn describe(&self) -> String {
        let names: Vec<String> = self.0.iter().map(|s| format!("'{s}'")).collect();
        names.join(" or ")
    }
}

/// A parameter differentiated: its key, the sets carrying it, the name
/// their elements read it by and its scene value.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSpec {
    /// The key as given (`tissue.nodal[0].k`).
    pub key: String,
    /// The sets.
    pub sets: SetSelector,
    /// The element parameter's name (`k`, `area_penalty`, …).
    pub name: String,
    /// The scene's value (the fields are proportional to it; 0 or unknown:
    /// every field moves by 1 per unit).
    pub value: f64,
}

/// The forms a key may take, for errors.
const FORMS: &str = "tissue.nodal[B].k|gamma|eps_c|n, tissue.vertex[B].k|gamma|eps_c|n, \
                     tissue.area_penalty, set[NAME].PARAM";

/// Parses comma-separated `keys` against the scene's tissue `spec` (for
/// the values; `None`: a scene without one, only `set[…]` keys then).
pub fn parse_keys(keys: &str, spec: Option<&TissueSpec>) -> Result<Vec<ParamSpec>, String> {
    let keys: Vec<&str> = keys
        .split(',')
        .map(str::trim)
        .filter(|k| !k.is_empty())
        .collect();
    if keys.is_empty() {
        return Err(format!(
            "no parameter key given: name one or more of {FORMS}"
        ));
    }
    let mut out: Vec<ParamSpec> = Vec::new();
    for key in keys {
        let p = parse_key(key, spec)?;
        if out.iter().any(|q| q.key == p.key) {
            return Err(format!("parameter key `{key}` given twice: name it once"));
        }
        out.push(p);
    }
    Ok(out)
}

fn parse_key(key: &str, spec: Option<&TissueSpec>) -> Result<ParamSpec, String> {
    let bad = |why: &str| format!("sensitivity key `{key}`: {why}; the forms are {FORMS}");
    if let Some(rest) = key.strip_prefix("set[") {
        let (name, param) = rest
            .split_once("].")
            .ok_or_else(|| bad("expected set[NAME].PARAM"))?;
        if name.is_empty() || param.is_empty() {
            return Err(bad("the set's name and the parameter must not be empty"));
        }
        return Ok(ParamSpec {
            key: key.to_string(),
            sets: SetSelector(vec![name.to_string()]),
            name: param.to_string(),
            value: 0.0,
        });
    }
    let spec = spec.ok_or_else(|| bad("this scene has no tissue; use set[NAME].PARAM"))?;
    if key == "tissue.area_penalty" {
        return Ok(ParamSpec {
            key: key.to_string(),
            sets: SetSelector(vec![sets::AREA.to_string()]),
            name: "area_penalty".to_string(),
            value: spec.area_penalty,
        });
    }
    let (network, first, rest) = if let Some(r) = key.strip_prefix("tissue.nodal[") {
        (&spec.nodal, sets::NODAL, r)
    } else if let Some(r) = key.strip_prefix("tissue.vertex[") {
        (&spec.vertex, sets::VERTEX, r)
    } else {
        return Err(bad("not a key sensitivities know"));
    };
    let (index, field) = rest
        .split_once("].")
        .ok_or_else(|| bad("expected [B].FIELD after the network"))?;
    let b: usize = index
        .parse()
        .map_err(|_| bad("the branch index is not a number"))?;
    let branch = network.branches.get(b).ok_or_else(|| {
        bad(&format!(
            "the network has {} branch(es), indices 0…",
            network.branches.len()
        ))
    })?;
    let value = match (field, branch.material) {
        ("k", _) => branch.k,
        ("gamma", Material::Active { gamma, .. } | Material::PowerLaw { gamma, .. }) => gamma,
        ("eps_c", Material::Active { eps_c, .. } | Material::PowerLaw { eps_c, .. }) => eps_c,
        ("n", Material::PowerLaw { n, .. }) => n,
        ("gamma" | "eps_c" | "n", m) => {
            return Err(bad(&format!(
                "branch {b}'s law ({m:?}) has no `{field}` that sensitivities differentiate"
            )));
        }
        _ => return Err(bad(&format!("`{field}` is not k, gamma, eps_c or n"))),
    };
    Ok(ParamSpec {
        key: key.to_string(),
        sets: SetSelector(vec![sets::branch(first, b)]),
        name: field.to_string(),
        value,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_keys_name_the_forms() {
        let e = parse_keys("tissue.foo", None).unwrap_err();
        assert!(e.contains("tissue.foo") && e.contains("set[NAME]"), "{e}");
        assert!(parse_keys(" ", None).is_err());
        let p = parse_keys("set[perimeter].Gamma", None).unwrap();
        assert_eq!(p[0].name, "Gamma");
        assert!(p[0].sets.selects("perimeter"));
    }
}
