"""Fig. 4.14: the wounded tissue (S7, 81 cells, 5 ablated) at the ablation,
when the wound ring starts contracting and at the end — cells by area
change, nodal and vertex bars by tension — remodelled with the split and
with the full Equilibrium-Preserving Map, in one colour range per quantity.

    python python/examples/gallery/fig_4_14.py [OUT_DIR]
"""

import sys

import matplotlib.pyplot as plt
import numpy as np

from _gallery import MINUTES_PER_UNIT, Section, attempt, column, environ_work, out_dir, pct, save
from _wound import phase_steps, tissue_grid

MAPS = [("split EPM", "s7"), ("full EPM", "s7-full")]


def ring_stats(frame):
    """(mean tension of the wound-ring vertex bars, mean of the other
    vertex bars, largest nodal-bar tension) at ``frame``."""
    vb = frame.vertex_bar_fields
    t = np.asarray(vb["tension"], dtype=float)
    ring = np.asarray(vb["wound_ring"]) != 0
    nodal = np.asarray(frame.nodal_bar_fields["tension"], dtype=float)
    return (float(t[ring].mean()) if ring.any() else float("nan"), float(t[~ring].mean()), float(nodal.max()))


def make(out, work):
    runs = {label: attempt(scene, work, label, frames="all") for label, scene in MAPS}
    rows, stats = [], {}
    for label, o in runs.items():
        if o.failed:
            raise RuntimeError(f"Fig. 4.14: {o.legend()}: {o.cause}")
        steps = phase_steps(o.series)
        rows.append((label, [o.frames[s] for s in steps]))
        series_ring = column(o.series, "ring_tension")
        ring_phase = np.asarray(o.series["phase"], dtype=object) == "ring"
        stats[label] = {
            "steps": steps,
            "at": [ring_stats(o.frames[s]) for s in steps],
            "ring_mean": float(np.mean(series_ring[ring_phase])),
            "ring_max": float(np.max(series_ring[ring_phase])),
            "r_end": o.summary["final_wound_ratio"],
            "events": o.summary["remodelling_events"],
        }
    fig = plt.figure(figsize=(12, 8.6))
    limits = tissue_grid(fig, rows, ["ablation", "ring contracts", "final"])
    save(fig, out / "fig_4_14.png")
    split, full = stats["split EPM"], stats["full EPM"]
    a, ring, final = split["steps"]

    def describe(label, s):
        return (
            f"{label}: the ring's vertex bars carry {s['at'][1][0]:.3f} E/ℓ on average when the ring contracts "
            f"(step {ring}) and {s['at'][2][0]:.3f} at the end (the other vertex bars {s['at'][2][1]:.3f}), "
            f"{s['ring_mean']:.3f} averaged over the ring phase (peak {s['ring_max']:.3f}); the largest nodal-bar "
            f"tension at the end is {s['at'][2][2]:.3f} E/ℓ; {s['events']} remodelling events; final r_A = "
            f"{pct(s['r_end'])}"
        )

    kept = split["ring_mean"] > full["ring_mean"]
    return Section(
        "4.14",
        "the wound at ablation, ring contraction and the end: split vs full EPM",
        "fig_4_14.png",
        "S7 remodelled, maps of the tissue at the ablation, ring and final stages: the split EPM keeps the high "
        "tension of the wound ring in the vertex network, the full EPM smears it into the nodal network.",
        f"steps {a}, {ring} and {final} (t = "
        + ", ".join(f"{rows[0][1][k].time * MINUTES_PER_UNIT:.2f}" for k in range(3))
        + " min), "
        f"one colour range per quantity over all six panels "
        f"(area change ±{limits['cells'][1]:.3g}, nodal bars ±{limits['nodal_bars'][1]:.3g}, vertex bars "
        f"±{limits['vertex_bars'][1]:.3g} E/ℓ; ablated cells grey, hatched, outside the range; the ring in "
        f"magenta). {describe('Split EPM', split)}. {describe('Full EPM', full)}.",
        (
            "as the source: the split EPM's ring keeps more tension than the full EPM's over the ring phase."
            if kept
            else f"not as the source: over the ring phase the split EPM's ring carries {split['ring_mean']:.3f} E/ℓ "
            f"on average, less than the full EPM's {full['ring_mean']:.3f}; the full EPM does move tension into the "
            f"nodal network (largest nodal-bar tension at the end {full['at'][2][2]:.3f} against "
            f"{split['at'][2][2]:.3f} E/ℓ with the split EPM). S7's remodelled runs are still being worked on; "
            "this figure and its numbers regenerate from them."
        )
        + f" Time: 1 T = {MINUTES_PER_UNIT:g} min, the code's reading of the wound scene's unit (docs/SCENES.md); "
        "the source gives no Δt (docs/MODEL.md §12.4).",
        "`s7` (split EPM) and `s7-full` at their built-in sizes, every step framed in memory.",
    )


if __name__ == "__main__":
    print(make(out_dir(sys.argv), environ_work()).markdown())
