//! What the model does physically in the hard cases, reported per step
//! (MODEL.md §6: a relaxed vertex stays inside its triangle; nodal
//! triangles keep their orientation): the diagnostics find what an
//! independent audit found — they report, they do not yet enforce.

use monolayer::scenes::stretch::{Stretch, run_stretch};
use monolayer::scenes::wound::{WoundHealing, run_wound};

#[test]
fn relaxed_vertices_leaving_their_triangle_and_inverted_triangles_are_reported() {
    // S6 (k_V = 0.5, λ_ξ = 1e-4): one boundary vertex slightly outside
    let s6 = run_stretch(&Stretch::s6(0.5, Some(1e-4))).unwrap();
    let b = s6.steps[0].min_barycentric.unwrap();
    eprintln!("S6: smallest barycentric coordinate {b:.4}");
    assert!((b + 0.0120).abs() < 5e-4, "{b}");
    assert_eq!(s6.steps[0].inverted_triangles, Some(0));
    // a plain S5 has no relaxed vertex: nothing to report
    let s5 = run_stretch(&Stretch {
        steps: 2,
        ..Stretch::s5(1.0, 0.1, 5.0)
    })
    .unwrap();
    assert_eq!(s5.steps[1].min_barycentric, None);
    // S7 on a fixed topology: triangles invert before the ablation
    let s7 = run_wound(&WoundHealing::s7(10, 5, None), &mut |_, _, _, _| {}).unwrap();
    let first = s7
        .steps
        .iter()
        .find(|s| s.inverted_triangles > 0)
        .map(|s| s.step);
    let last = s7.steps.last().unwrap();
    let b = last.min_barycentric.unwrap();
    eprintln!(
        "S7 fixed: first inverted nodal triangle at step {first:?}, {} of 200 at step {}; smallest barycentric coordinate {b:.3}",
        last.inverted_triangles, last.step
    );
    assert_eq!(first, Some(42));
    assert_eq!(last.inverted_triangles, 11);
    assert!((b + 0.263).abs() < 5e-3, "{b}");
}
