use monolayer::scenes::wound::{WoundHealing, run_wound};
fn main() {
    let mut scene = WoundHealing::s7(10, 5, None);
    scene.contract_steps = 12;
    scene.ring_delay = 0;
    scene.heal_steps = 0;
    scene.newton.max_iterations = 300;
    let r = run_wound(&scene, &mut |t, m, u, s| {
        let e = t.energies(m, u);
        let mut lmin = f64::INFINITY;
        for e2 in t.topology.interior_edges() {
            let [i, j] = e2.triangles.map(|k| k as usize);
            let (a, b) = (t.vertex_position(u, i), t.vertex_position(u, j));
            lmin = lmin.min((a[0] - b[0]).hypot(a[1] - b[1]));
        }
        println!(
            "step {} it {} W {:.3} {:.3} {:.3} min vertex bar {:.4}",
            s.step, s.iterations, e.nodal, e.vertex, e.area, lmin
        );
    });
    if let Err(e) = r {
        println!("{e}");
    }
}
