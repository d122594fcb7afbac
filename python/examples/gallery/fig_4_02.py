"""Fig. 4.2: the cell-centred aggregate in 3D (S2) pulled by a ramped
force, on a frozen tetrahedralisation and on a Delaunay-updated one — the
loaded face's mean displacement against the force — beside the 2D S1 with
the same loading, whose remodelled curve jumps where the 3D one is smooth.

    python python/examples/gallery/fig_4_02.py [OUT_DIR]
"""

import sys

import matplotlib.pyplot as plt
import numpy as np

from _gallery import Section, attempt, column, environ_work, out_dir, save


def nonlinearity(force, disp):
    """The largest distance of the curve from its least-squares line through
    the origin, relative to the largest displacement."""
    slope = float(np.dot(force, disp) / np.dot(force, force))
    return float(np.max(np.abs(disp - slope * force)) / np.max(np.abs(disp)))


def slope_jump(force, disp):
    """The largest change of the slope dδ/dF from one step to the next,
    relative to the mean slope (docs/MODEL.md §13's measure of smoothness)."""
    slopes = np.diff(disp) / np.diff(force)
    return float(np.max(np.abs(np.diff(slopes))) / np.mean(slopes))


def make(out, work):
    runs = {
        "3D frozen (s2)": attempt("s2", work, "3D frozen (s2)"),
        "3D Delaunay-updated (s2-remodel)": attempt("s2-remodel", work, "3D Delaunay-updated (s2-remodel)"),
        "2D frozen (s1)": attempt("s1", work, "2D frozen (s1)"),
        "2D Delaunay-updated (s1-remodel)": attempt("s1-remodel", work, "2D Delaunay-updated (s1-remodel)"),
    }
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    stats = {}
    for (label, o), ax, style in zip(runs.items(), [axes[0], axes[0], axes[1], axes[1]], ["-", "--", "-", "--"]):
        f, d = column(o.series, "force"), column(o.series, "displacement")
        events = int(np.nansum(column(o.series, "nodal_events")))
        stats[label] = (nonlinearity(f, d), slope_jump(f, d), events, d[-1], f[-1])
        ax.plot(f, d, style, marker="." if "updated" in label else None, markevery=4,
                label=f"{o.legend()}: {events} neighbour changes")
    for ax, title in zip(axes, ["S2: 225 nodes, 3D aggregate", "S1: 45 nodes, 2D (for comparison)"]):
        ax.set_xlabel("force F (E/ℓ), ramped over 80 steps")
        ax.set_ylabel("mean displacement of the loaded nodes (ℓ)")
        ax.set_title(title)
        ax.grid(True, color="0.9")
        ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, out / "fig_4_02.png")
    fr3, dy3, fr2, dy2 = (stats[k] for k in runs)
    ours = (
        f"frozen, the displacement is linear in the force but for the bars' geometric non-linearity: it leaves its "
        f"line through the origin by at most "
        f"{100 * fr3[0]:.2g} % of its end value in 3D ({100 * fr2[0]:.2g} % in 2D). Updated, the 3D aggregate has "
        f"{dy3[2]} neighbour change(s) and ends at δ = {dy3[3]:.4f} ℓ against {fr3[3]:.4f} ℓ frozen "
        f"({100 * (dy3[3] / fr3[3] - 1):+.1f} %); its largest step-to-step "
        f"change of slope dδ/dF is {dy3[1]:.3g}× the mean slope, against {dy2[1]:.3g}× in 2D "
        f"({dy2[2]} neighbour changes, δ {100 * (dy2[3] / fr2[3] - 1):+.1f} % over frozen)."
    )
    return Section(
        "4.2",
        "3D cell-centred extension, frozen vs dynamic topology",
        "fig_4_02.png",
        "S2, 225 nodes in a cube with one end fixed and a force ramped over 80 steps on the other, elastic bars: "
        "the frozen tetrahedralisation responds linearly; the Delaunay-updated one non-linearly, growing more "
        "smoothly than the 2D S1, whose remodelled curve jumps at neighbour changes.",
        ours,
        "the measure of smoothness (the largest jump of slope relative to the mean slope) is ours, after "
        "docs/MODEL.md §13; the source shows the curves only. The loading (a total force of 4 E/ℓ in 3D) is the "
        "built-in scene's.",
        "`s2`, `s2-remodel`, `s1`, `s1-remodel` at their built-in sizes.",
    )


if __name__ == "__main__":
    print(make(out_dir(sys.argv), environ_work()).markdown())
