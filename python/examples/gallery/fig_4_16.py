"""Fig. 4.16: the larger wound — S7 on the 20×20 grid (361 cells, 7
ablated) — on a fixed topology and remodelled with the split
Equilibrium-Preserving Map: r_A(t) in minutes, and the tissue at the
ablation, when the ring contracts and at the end, in one colour range per
quantity.

    python python/examples/gallery/fig_4_16.py [OUT_DIR]
"""

import sys

import matplotlib.pyplot as plt

from _gallery import MINUTES_PER_UNIT, Section, attempt, environ_work, out_dir, pct, save
from _wound import closure_time, phase_steps, tissue_grid, wound_curve

RUNS = [("fixed topology", "s7-large"), ("split EPM", "s7-large-remodel")]


def make(out, work):
    runs = {label: attempt(scene, work, label, frames="all") for label, scene in RUNS}
    fig = plt.figure(figsize=(15, 7.2))
    left, right = fig.subfigures(1, 2, width_ratios=[1.0, 2.1])
    ax = left.add_subplot(111)
    stats, rows = {}, []
    for k, (label, o) in enumerate(runs.items()):
        t, r = wound_curve(ax, o, color=f"C{k}")
        stats[label] = (t, r, o)
        if o.frames:
            rows.append((label, [o.frames[s] for s in phase_steps(o.series)]))
    ax.axhline(100, color="grey", lw=0.6)
    ax.set_xlabel(f"time since the ablation (min; 1 T = {MINUTES_PER_UNIT:g} min)")
    ax.set_ylabel("wounded-area ratio r_A (%)")
    ax.set_title("S7, 20×20 grid: 361 cells, 7 ablated", fontsize=10)
    ax.grid(True, color="0.9")
    ax.legend(fontsize=8)
    left.subplots_adjust(left=0.18, right=0.95, top=0.93, bottom=0.1)
    tissue_grid(right, rows, ["ablation", "ring", "final"])
    save(fig, out / "fig_4_16.png")

    def describe(label):
        t, r, o = stats[label]
        close = closure_time(t, r)
        return (
            f"{o.legend()}: peak {pct(r.max())} at {t[r.argmax()]:.2f} min, "
            + (f"below 50 % at {close:.2f} min, " if close is not None else "never below 50 %, ")
            + f"final {pct(r[-1])}"
            + (f", {o.summary['remodelling_events']} remodelling events" if o.summary else "")
        )

    small = ", ".join(describe(label) for label, _ in RUNS)
    return Section(
        "4.16",
        "the 20×20 wound, fixed and remodelled",
        "fig_4_16.png",
        "S7 also run on the 20×20 grid (361 cells) with 7 ablated cells; the scene's claims are those of the "
        "10×10 wound: r_A recoils above 100 %, then the wound closes.",
        small + ".",
        "docs/MODEL.md §10 names the 20×20 scene but not what its figure shows beyond the 10×10 claims, so the "
        "comparison is with Fig. 4.15's default curves. Time: 1 T = "
        f"{MINUTES_PER_UNIT:g} min (docs/SCENES.md), as in Fig. 4.15.",
        "`s7-large`, `s7-large-remodel` at their built-in sizes, every step framed in memory.",
    )


if __name__ == "__main__":
    print(make(out_dir(sys.argv), environ_work()).markdown())
