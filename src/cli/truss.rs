//! `run truss`: the built-in example beyond the tissue scenes, a loaded
//! Pratt truss solved by Newton and printed.

use super::print_quietly;

pub(super) fn truss() -> Result<(), Box<dyn std::error::Error>> {
    use monolayer::prelude::*;
    let panels = 6;
    let mut truss = BarNetwork::pratt_truss(panels, 1.0, 100.0);
    let node = panels + 1 + panels / 2;
    truss.load(node, [0.0, -2.0]);
    let mut system = truss.system()?;
    let mut u = truss.state();
    say!(
        "scene 'truss': {} nodes, {} bars",
        truss.nodes.len(),
        truss.bars.len()
    );
    let mut iterations = String::new();
    let solved = system.solve(&mut u, &NewtonOptions::default(), &mut |it: &Iteration| {
        iterations += &format!(
            "  iteration {:2}: ‖g‖ = {:9.3e}\n",
            it.iteration, it.residual_norm
        );
    });
    print_quietly(&iterations)?;
    let report = solved?;
    let r = system.reactions(&u);
    say!(
        "converged in {} iterations; mid-span deflection {:.6}; support reactions {:.6}, {:.6}",
        report.iterations,
        truss.position(&u, node)[1] - truss.nodes[node][1],
        r.node(0)[1],
        r.node(panels)[1]
    );
    Ok(())
}
