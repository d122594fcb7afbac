"""S7 wound healing from Python: the wound-area ratio r_A(t), and the tissue
at the end with its cells coloured by area change and its vertex bars by
tension (the source's figure 4.14), from the arrays a run returns.

    python python/examples/wound_healing.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.colors import TwoSlopeNorm  # noqa: E402

import monolayer  # noqa: E402


def main(out):
    out.mkdir(parents=True, exist_ok=True)
    r = monolayer.run("s7", frames=[60, 102], progress=False)
    s = r.series
    wounded = s[s["phase"] != "contraction"]
    ablation = wounded["time"].iloc[0]
    ring = s.loc[s["phase"] == "ring", "time"].iloc[0]

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(wounded["time"], 100 * wounded["wound_ratio"], marker=".", label="$r_A$")
    for t, what in [(ablation, "ablation"), (ring, "ring contracts")]:
        ax.axvline(t, color="grey", ls="--", lw=0.8)
        ax.annotate(what, (t, ax.get_ylim()[1]), rotation=90, va="top", ha="right", fontsize=8)
    ax.set_xlabel("time $t$ [T]")
    ax.set_ylabel("wound area / area at ablation [%]")
    ax.set_title(f"S7: final $r_A$ = {100 * r.summary['final_wound_ratio']:.1f} %")
    fig.tight_layout()
    fig.savefig(out / "wound_ratio.png", dpi=150)

    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    for ax, step in zip(axes, [60, 102]):
        f = r.frame(step)
        xy = f.vertices[:, :2]
        change = f.cell_fields["area_change"]
        norm = TwoSlopeNorm(vcenter=0.0, vmin=min(change.min(), -1e-3), vmax=max(change.max(), 1e-3))
        cells = PolyCollection([xy[c] for c in f.cells], array=change, cmap="RdBu_r", norm=norm)
        ablated = f.cell_fields["ablated"].astype(bool)
        ax.add_collection(cells)
        ax.add_collection(
            PolyCollection([xy[c] for c, a in zip(f.cells, ablated) if a], facecolor="none", hatch="///", edgecolor="k")
        )
        tension = f.vertex_bar_fields["tension"]
        bars = LineCollection(xy[f.vertex_bars], array=tension, cmap="viridis", linewidths=2)
        ax.add_collection(bars)
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(f"step {step} (t = {f.time:g})")
        fig.colorbar(cells, ax=ax, shrink=0.7, label="area change $A/A_0 - 1$")
        fig.colorbar(bars, ax=ax, shrink=0.7, label="vertex-bar tension")
    fig.tight_layout()
    fig.savefig(out / "wound_tissue.png", dpi=150)
    print(f"wrote {out / 'wound_ratio.png'} and {out / 'wound_tissue.png'}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/python-examples"))
