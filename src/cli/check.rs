//! `check-tangents`: every built-in element's residual and tangent
//! checked, as a report or JSON.

use monolayer::elements::check::{self, Bounds};

/// `check-tangents`: the report, and an error when an element fails its
/// bounds.
pub(super) fn check_tangents(
    json: bool,
    samples: usize,
    seed: u64,
    bounds: Bounds,
) -> Result<(), Box<dyn std::error::Error>> {
    let reports = check::check_builtin(samples.max(1), seed);
    let ok = reports.iter().all(|r| r.passes(&bounds));
    if json {
        let elements: Vec<_> = reports
            .iter()
            .map(|r| {
                let w = &r.worst;
                serde_json::json!({
                    "element": r.label,
                    "samples": r.samples,
                    "has_hand": r.has_hand,
                    "passed": r.passes(&bounds),
                    "worst_sample": r.worst_sample,
                    "residual_hand_vs_ad": w.residual_hand_ad,
                    "tangent_hand_vs_ad": w.tangent_hand_ad,
                    "energy_hand_vs_ad": w.energy_hand_ad,
                    "residual_ad_vs_full_ad": w.residual_ad_full,
                    "tangent_ad_vs_full_ad": w.tangent_ad_full,
                    "residual_ad_vs_fd": w.residual_ad_fd,
                    "tangent_ad_vs_fd": w.tangent_ad_fd,
                })
            })
            .collect();
        let doc = serde_json::json!({
            "seed": seed,
            "bounds": { "exact": bounds.exact, "finite_difference": bounds.finite_difference },
            "passed": ok,
            "elements": elements,
        });
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        say!(
            "bounds: hand/AD and AD/full AD ≤ {:.0e}, AD/FD ≤ {:.0e} (relative, ∞-norm)",
            bounds.exact,
            bounds.finite_difference
        );
        for r in &reports {
            say!("{} {r}", if r.passes(&bounds) { "ok  " } else { "FAIL" });
        }
    }
    let failed = reports.iter().filter(|r| !r.passes(&bounds)).count();
    if failed > 0 {
        return Err(format!("{failed} of {} elements exceed the bounds", reports.len()).into());
    }
    Ok(())
}
