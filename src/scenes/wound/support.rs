//! What holds a wound scene's tissue: the clamped rows of nodes from the
//! outer boundary, or a free boundary's statically determinate support.

use crate::tissue::Tissue;

/// The nodes held: with `rows` ≥ 1 the nodes within `rows` rows of the
/// boundary (each held in x and y); with 0, a free boundary's support,
/// `[a, b]` (`a` held in x and y, `b` in y: see
/// [`WoundHealing::clamped_rows`](super::WoundHealing::clamped_rows)).
/// The rows: the boundary nodes, then (each further row) the nodes joined
/// to a clamped one by an edge.
pub(super) fn clamped_nodes(t: &Tissue, rows: usize) -> Vec<usize> {
    if rows == 0 {
        // the free boundary's support: the nodes of least and largest x
        // (ties: the lower index)
        let by_x = |a: &(usize, &[f64; 2]), b: &(usize, &[f64; 2])| a.1[0].total_cmp(&b.1[0]);
        let least = t.nodes.iter().enumerate().min_by(by_x).map(|(i, _)| i);
        let largest = t
            .nodes
            .iter()
            .enumerate()
            .rev()
            .max_by(by_x)
            .map(|(i, _)| i);
        return match (least, largest) {
            (Some(a), Some(b)) if a != b => vec![a, b],
            _ => Vec::new(),
        };
    }
    let mut clamped = vec![false; t.nodes.len()];
    t.boundary_nodes()
        .into_iter()
        .for_each(|i| clamped[i] = true);
    for _ in 1..rows {
        let next: Vec<usize> = t
            .topology
            .edges()
            .iter()
            .filter_map(|e| {
                let [a, b] = e.nodes.map(|n| n as usize);
                match (clamped[a], clamped[b]) {
                    (true, false) => Some(b),
                    (false, true) => Some(a),
                    _ => None,
                }
            })
            .collect();
        next.into_iter().for_each(|i| clamped[i] = true);
    }
    (0..clamped.len()).filter(|&i| clamped[i]).collect()
}
