//! S4's claim under MODEL.md §12b.7, asserted over seeds 1–5 (issue 38).
//!
//! The source says remodelling "has a more acute effect on the curved
//! monolayer, observed only for larger imposed displacements". Its S4
//! set-up is not fully stated, and the end-value reading (a lower
//! remodelled/frozen ratio of `R_TOT` at `u_x = 20` on the cylinder) does
//! not hold here (docs/SURFACES.md). §12b.7 reads it as a *rate*: over
//! `u_x` from 12 to 20 the ratio falls by more on the half-cylinder (S4)
//! than on the flat S3 with the same grips (`ends_held`: both ends held in
//! every component, the right one moved in `x`). This file asserts that
//! reading at every seed of the perturbation, 1 to 5, with M1 and the
//! source's remodelling with relaxation (refresh), as `monolayer run s4
//! --seed N` and `monolayer run s3 --seed N --set loading.ends_held=true`
//! run them (and their frozen twins `s4-frozen`, `remodel.policy=none`).

use monolayer::remodel::RestPolicy;
use monolayer::scenes::pull::S3Material;
use monolayer::scenes::stretch::{Stretch, StretchStep, run_stretch, run_surface_stretch};

/// The two pulls between which the ratio's fall is measured (cell
/// spacings; steps 60 and 100 of S3's 100 steps of 0.2).
const FROM: f64 = 12.0;
const TO: f64 = 20.0;

/// `R_TOT` at the step whose pull is `u_x`.
fn reaction_at(steps: &[StretchStep], u_x: f64, what: &str) -> f64 {
    steps
        .iter()
        .find(|s| (s.u_x - u_x).abs() < 1e-9)
        .unwrap_or_else(|| panic!("{what}: no step at u_x = {u_x}"))
        .reaction
}

/// The remodelled/frozen ratio of `R_TOT` at `FROM` and at `TO`.
fn ratios(remodelled: &[StretchStep], frozen: &[StretchStep], what: &str) -> (f64, f64) {
    let ratio = |u_x| reaction_at(remodelled, u_x, what) / reaction_at(frozen, u_x, what);
    (ratio(FROM), ratio(TO))
}

/// Seed `seed`: the flat and the curved ratios at `u_x` = 12 and 20.
fn measure(seed: u64) -> [(f64, f64); 2] {
    let refresh = Some(RestPolicy::Refresh);
    let flat = |policy| Stretch {
        seed,
        ends_held: true,
        ..Stretch::s3(S3Material::Elastic, policy)
    };
    let curved = |policy| Stretch {
        seed,
        ..Stretch::s4(S3Material::Elastic, policy)
    };
    let run = |scene: &Stretch, what: &str| -> Vec<StretchStep> {
        let steps = if scene.surface.is_plane() {
            run_stretch(scene).map(|r| r.steps)
        } else {
            run_surface_stretch(scene).map(|r| r.steps)
        }
        .unwrap_or_else(|e| panic!("seed {seed}, {what}: {e}"));
        assert_eq!(steps.len(), 100, "seed {seed}, {what}: every step");
        steps
    };
    let flat_ratios = ratios(
        &run(&flat(refresh), "flat remodelled"),
        &run(&flat(None), "flat frozen"),
        "flat",
    );
    let curved_ratios = ratios(
        &run(&curved(refresh), "curved remodelled"),
        &run(&curved(None), "curved frozen"),
        "curved",
    );
    [flat_ratios, curved_ratios]
}

/// Over `u_x` 12 → 20, the remodelled/frozen ratio of `R_TOT` falls by
/// more on the half-cylinder than on the flat sheet, at each of seeds 1–5.
/// The fall is the difference `ratio(12) − ratio(20)`. Measured (seed:
/// flat, cylinder): 1: 0.169, 0.606; 2: 0.110, 0.644; 3: 0.298, 0.573;
/// 4: 0.217, 0.536; 5: 0.280, 0.634 — the cylinder's exceeds the flat
/// one's by 0.275 to 0.534; asserted: by more than 0.2 at every seed. The
/// end-value reading stays a finding, pinned too: at `u_x = 20` the
/// cylinder keeps the larger ratio at every seed (0.268–0.397 against
/// 0.115–0.220).
#[test]
fn the_curved_monolayers_ratio_falls_more_than_the_flat_ones_at_seeds_1_to_5() {
    let mut margins = Vec::new();
    for seed in 1..=5 {
        let [(f12, f20), (c12, c20)] = measure(seed);
        let (flat_drop, curved_drop) = (f12 - f20, c12 - c20);
        eprintln!(
            "seed {seed}: remodelled/frozen R_TOT at u_x = 12 → 20: flat {f12:.3} → {f20:.3} (drop {flat_drop:.3}), cylinder {c12:.3} → {c20:.3} (drop {curved_drop:.3})"
        );
        for r in [f12, f20, c12, c20] {
            assert!(r.is_finite() && r > 0.0, "seed {seed}: ratio {r}");
        }
        margins.push((seed, curved_drop - flat_drop, c20 - f20));
    }
    for (seed, margin, end) in margins {
        assert!(
            margin > 0.2,
            "seed {seed}: the cylinder's drop exceeds the flat one's by {margin:.3} only"
        );
        assert!(
            end > 0.0,
            "seed {seed}: at u_x = 20 the cylinder's ratio is below the flat one's by {:.3}: the end-value reading now holds (docs/SURFACES.md)",
            -end
        );
    }
}
