"""Fig. 4.10: the hybrid stretch (S5, 81 cells, 30 % in 60 steps) — the
reaction and the energy of each network against the extension — for a nodal
network ten times stiffer than the vertex one and ten times softer, on a
fixed topology and on a Delaunay-updated one with no map, the full and the
split Equilibrium-Preserving Map.

    python python/examples/gallery/fig_4_10.py [OUT_DIR]
"""

import sys

import matplotlib.pyplot as plt

from _gallery import Section, attempt, column, environ_work, out_dir, save

#: The vertex bars' stiffness k_V of the built-in s5; k_D is set from it.
K_VERTEX = 0.1

#: (label, scene, keys): the fixed topology without areas, as the
#: remodelled scenes run (s5's own λ_A = 5 max(k) is set to 0), and the
#: three maps on the updated topology.
CASES = [
    ("fixed topology", "s5", {"tissue.area_penalty": 0.0}),
    ("updated, no map", "s5-remodel", {"remodel.map": "none"}),
    ("updated, full EPM", "s5-remodel", {}),
    ("updated, split EPM", "s5-split", {}),
]

RATIOS = [10.0, 0.1]


def make(out, work):
    runs = {}
    for ratio in RATIOS:
        for label, scene, keys in CASES:
            keys = {**keys, "tissue.nodal[0].k": ratio * K_VERTEX, "tissue.vertex[0].k": K_VERTEX}
            runs[ratio, label] = attempt(scene, work, label, overrides=keys, folder=f"kD {ratio:g} kV {label}")
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    for row, ratio in enumerate(RATIOS):
        for k, (label, _, _) in enumerate(CASES):
            o = runs[ratio, label]
            u = column(o.series, "u_x")
            style = dict(color=f"C{k}", lw=2.2 - 0.45 * k)
            axes[row, 0].plot(u, column(o.series, "reaction"), label=o.legend(), **style)
            axes[row, 1].plot(u, column(o.series, "energy_nodal"), ls="-", label=f"{o.legend()}: nodal", **style)
            axes[row, 1].plot(u, column(o.series, "energy_vertex"), ls="--", label=f"{o.legend()}: vertex", **style)
        axes[row, 0].set_ylabel("reaction R_x (E/ℓ)")
        axes[row, 1].set_ylabel("energy (E)")
        for ax, what in zip(axes[row], ["reaction", "energies (nodal —, vertex – –)"]):
            ax.set_title(f"k_D = {ratio:g} k_V: {what}", fontsize=10)
            ax.set_xlabel("extension u_x (ℓ)")
            ax.grid(True, color="0.9")
        axes[row, 0].legend(fontsize=8)
        axes[row, 1].legend(fontsize=6.5, ncol=2)
    fig.tight_layout()
    save(fig, out / "fig_4_10.png")

    def end(ratio, label, name):
        return float(column(runs[ratio, label].series, name)[-1])

    parts = []
    for ratio in RATIOS:
        fixed, none = end(ratio, "fixed topology", "reaction"), end(ratio, "updated, no map", "reaction")
        maps = ", ".join(
            f"{lab.split(', ')[1]} {100 * (end(ratio, lab, 'reaction') / none - 1):+.2f} %"
            for lab, _, _ in CASES[2:]
        )
        total = {lab: end(ratio, lab, "energy_nodal") + end(ratio, lab, "energy_vertex") for lab, _, _ in CASES}
        events = int(column(runs[ratio, "updated, no map"].series, "nodal_events").sum())
        parts.append(
            f"k_D = {ratio:g} k_V: the final reaction is {fixed:.4g} E/ℓ fixed and {none:.4g} updated with no map "
            f"({events} nodal neighbour changes); against no map: {maps}. The total energy at the end, split EPM "
            f"against full: {100 * (total['updated, split EPM'] / total['updated, full EPM'] - 1):+.2f} % "
            f"(vertex network {100 * (end(ratio, 'updated, split EPM', 'energy_vertex') / end(ratio, 'updated, full EPM', 'energy_vertex') - 1):+.2f} %)."
        )
    failed = [o.legend() for o in runs.values() if o.failed]
    def off(ratio):
        return end(ratio, "updated, no map", "reaction") / end(ratio, "fixed topology", "reaction") - 1

    topology = "; ".join(
        f"at k_D = {ratio:g} k_V the updated topology with no map ends {100 * off(ratio):+.1f} % off the fixed "
        f"topology's reaction ({'barely affected, as the source' if abs(off(ratio)) < 0.05 else 'not barely affected'})"
        for ratio in RATIOS
    )
    return Section(
        "4.10",
        "hybrid stretch: reaction and energies, maps and stiffness ratios",
        "fig_4_10.png",
        "S5, a 10×10 grid (81 cells) stretched 30 % in 60 steps, quasi-static, k_D = 10 k_V and k_D = 0.1 k_V, "
        "with no map / the full / the split EPM, fixed and Delaunay-updated topology: on a fixed topology the maps "
        "give the reaction and energies of no map; on an updated one the reaction is barely affected; the split EPM "
        "drifts in energy when the vertex network is stiffer.",
        " ".join(parts) + (" Failed: " + "; ".join(failed) + "." if failed else ""),
        f"{topology}. All four curves run without cell-area energies (the remodelled built-in scenes have none, so the fixed "
        "topology's λ_A is set to 0 here; the built-in `s5` has λ_A = 5 max(k)). On a fixed topology a map is never "
        "applied (no topology changes), so the source's \"maps on a fixed topology\" curves are the fixed curve by "
        "construction and are not drawn separately. k_D = 0.1 k_V is k_D = 0.01 with the built-in k_V = 0.1.",
        "`s5 --set tissue.area_penalty=0`, `s5-remodel --set remodel.map=none`, `s5-remodel`, `s5-split`, each "
        "with `tissue.nodal[0].k` = 1 and 0.01 (`tissue.vertex[0].k` = 0.1).",
    )


if __name__ == "__main__":
    print(make(out_dir(sys.argv), environ_work()).markdown())
