"""What the wound figures (4.14, 4.15, 4.16) share: the wound scene's phase
steps read from its series, the tissue panels in one colour range per
quantity across every panel with one colour bar each, and r_A(t) in
minutes."""

import numpy as np

from monolayer import plot

from _gallery import MINUTES_PER_UNIT, column


def phase_steps(series):
    """``(ablation, ring, final)``: the first wounded step, the first step
    of the ring's contraction and the last step, from the ``phase``
    column."""
    phase = np.asarray(series["phase"], dtype=object)
    step = column(series, "step").astype(int)
    wounded = np.flatnonzero(phase != "contraction")
    ring = np.flatnonzero(phase == "ring")
    return int(step[wounded[0]]), int(step[ring[0]]) if len(ring) else None, int(step[-1])


def colour_bars(fig, caxes, limits):
    """One horizontal colour bar per coloured network over ``limits`` (the
    plot module's maps: signed fields on RdBu_r centred on 0)."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import TwoSlopeNorm

    names = {"cells": "cell area change A/A0 − 1", "nodal_bars": "nodal-bar tension (E/ℓ)",
             "vertex_bars": "vertex-bar tension (E/ℓ)"}
    for cax, (network, (lo, hi)) in zip(caxes, limits.items()):
        norm = TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)
        bar = fig.colorbar(ScalarMappable(norm=norm, cmap=colormaps["RdBu_r"]), cax=cax, orientation="horizontal")
        bar.set_label(names[network])


def tissue_grid(fig, rows, titles):
    """Draws ``rows`` (``[(row label, [frames])]``) as a grid of tissues in
    one colour range per quantity over every panel, the colour bars in a
    row below; returns the limits."""
    frames = [f for _, fs in rows for f in fs]
    limits = plot.shared_limits(frames, cells="area_change", edges="tension")
    ncol = max(len(fs) for _, fs in rows)
    grid = fig.add_gridspec(len(rows) + 1, ncol, height_ratios=[1.0] * len(rows) + [0.035],
                            left=0.01, right=0.99, top=0.95, bottom=0.07, hspace=0.22, wspace=0.04)
    for i, (label, fs) in enumerate(rows):
        for j, f in enumerate(fs):
            ax = fig.add_subplot(grid[i, j])
            plot.tissue(f, cells="area_change", edges="tension", ax=ax, colorbar=False, limits=limits)
            ax.set_title(f"{label}, {titles[j]}\nstep {f.step}, t = {f.time * MINUTES_PER_UNIT:.2f} min", fontsize=9)
    q = len(limits)
    bars = grid[len(rows), :].subgridspec(1, 2 * q + 1, width_ratios=[0.15] + [1.0, 0.3] * (q - 1) + [1.0, 0.15])
    colour_bars(fig, [fig.add_subplot(bars[0, 1 + 2 * k]) for k in range(q)], limits)
    return limits


def wound_curve(ax, outcome, **style):
    """r_A (%) of ``outcome`` against the time in minutes since the
    ablation; returns ``(t, r_A)``."""
    s = outcome.series
    ratio = column(s, "wound_ratio")
    t = column(s, "time") * MINUTES_PER_UNIT
    keep = np.isfinite(ratio)
    if not keep.any():
        return np.zeros(0), np.zeros(0)
    t0 = t[keep][0]
    if keep.sum() < 4:  # a run that failed soon after the ablation: its few points marked
        style = {"marker": "o", "markersize": 4, **style}
    ax.plot(t[keep] - t0, 100 * ratio[keep], label=outcome.legend(), **style)
    return t[keep] - t0, ratio[keep]


def closure_time(t, ratio, level=0.5):
    """The first time (min) after the peak at which r_A falls below
    ``level``, else ``None``."""
    if not len(ratio):
        return None
    peak = int(np.argmax(ratio))
    below = np.flatnonzero(ratio[peak:] < level)
    return float(t[peak + below[0]]) if len(below) else None
