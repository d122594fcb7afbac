"""Fig. 4.4: the flat cell-centred monolayer (S3) pulled to u_x = 20 — the
total reaction R_TOT against u_x with the neighbour changes of each step,
remodelled with relaxation (new bars stress-free) and without (new bars keep
L0) — and the active M2 held after the pull, relaxing like a Maxwell fluid.

    python python/examples/gallery/fig_4_04.py [OUT_DIR]
"""

import sys

import matplotlib.pyplot as plt
import numpy as np

from _gallery import Section, attempt, column, environ_work, out_dir, save


def drop_stats(reaction, events):
    """(steps where the reaction fell, of them with a neighbour change, mean
    ΔR at steps with changes, mean ΔR at steps without)."""
    dr = np.diff(reaction)
    ev = events[1:] > 0
    falls = dr < 0
    return int(falls.sum()), int((falls & ev).sum()), float(dr[ev].mean()) if ev.any() else 0.0, float(dr[~ev].mean())


def make(out, work):
    runs = {
        "M1, relaxation (s3: refresh)": attempt("s3", work, "M1 relaxation (s3)"),
        "M1, no relaxation (s3-keep: keep L0)": attempt("s3-keep", work, "M1 no relaxation (s3-keep)"),
    }
    active = attempt("s3-active", work, "M2 active (s3-active)")
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), gridspec_kw={"width_ratios": [1.4, 1.4, 1]})
    stats = {}
    for (label, o), ax, colour in zip(runs.items(), axes[:2], ["C0", "C1"]):
        u, r = column(o.series, "u_x"), column(o.series, "reaction")
        ev = column(o.series, "nodal_events")
        stats[label] = (float(r.max()), float(u[r.argmax()]), int(ev.sum()), drop_stats(r, ev), r[-1])
        ax.plot(u, r, color=colour, label=o.legend())
        ax.set_xlabel("u_x (ℓ)")
        ax.set_ylabel("total reaction R_TOT (E/ℓ)", color=colour)
        twin = ax.twinx()
        twin.bar(u, ev, width=0.8 * (u[1] - u[0]), color="0.6", alpha=0.6)
        twin.set_ylabel("neighbour changes in the step", color="0.4")
        ax.set_zorder(twin.get_zorder() + 1)
        ax.patch.set_visible(False)
        ax.set_title(label, fontsize=10)
        ax.grid(True, color="0.9")
    t, r = column(active.series, "time"), column(active.series, "reaction")
    u = column(active.series, "u_x")
    held = np.flatnonzero(u >= u.max())[0]
    axes[2].plot(t, r, color="C2")
    axes[2].axvline(t[held], color="grey", ls="--", lw=0.8)
    axes[2].annotate("held", (t[held], r.max()), xytext=(4, -10), textcoords="offset points", fontsize=8)
    axes[2].set_xlabel("time t (T)")
    axes[2].set_ylabel("R_TOT (E/ℓ)")
    axes[2].set_title(active.legend().replace("M2 active", "M2 active, γ = 0.01"), fontsize=10)
    axes[2].grid(True, color="0.9")
    fig.tight_layout()
    save(fig, out / "fig_4_04.png")
    (a, b) = (stats[k] for k in runs)
    peak_a, at_hold = float(r[: held + 1].max()), float(r[held])
    ours = (
        f"with relaxation, R_TOT peaks at {a[0]:.3f} E/ℓ (u_x = {a[1]:.1f}) and ends at {a[4]:.3f}, over "
        f"{a[2]} neighbour changes; of the {a[3][0]} steps where it falls, {a[3][1]} have a change, and a step with "
        f"changes moves it by {a[3][2]:+.4f} E/ℓ on average against {a[3][3]:+.4f} without. Without relaxation it "
        f"peaks at {b[0]:.3f} E/ℓ (u_x = {b[1]:.1f}) over {b[2]} changes ({b[3][1]} of its {b[3][0]} falls at a "
        f"change). M2 (peak {peak_a:.3f} E/ℓ during the pull) held at u_x = {u.max():.0f}: R_TOT falls from "
        f"{at_hold:.3f} to {r[-1]:.4f} E/ℓ ({100 * r[-1] / at_hold:.1f} % of its value at the hold) in "
        f"{t[-1] - t[held]:.0f} T."
    )
    return Section(
        "4.4",
        "flat monolayer: R_TOT against u_x, with neighbour changes",
        "fig_4_04.png",
        "S3, an 11×10 cell-centred patch with X = 0 fixed and X = 11 pulled to u_x = 20, M1 elastic (k = 0.8) "
        "remodelled with and without relaxation (table 4.1): R_TOT against u_x, peaking near 2.5 for M1, its jumps "
        "at the steps with neighbour changes; with M2 (γ = 0.01) a held tissue relaxes to zero reaction "
        "(Maxwell-like).",
        ours,
        f"our M1 peak is {a[0] / 2.5:.2f}× the source's ≈ 2.5 (the same k = 0.8 and pull; the source's patch, "
        "perturbation and R_TOT's sum over the pulled side may differ from ours). "
        "The correlation of drops and changes is counted here per step, where the source shows it by eye; the "
        "neighbour changes are our in-step events (the scene's default `remodel_events = \"in-step\"`), which can "
        "differ in number from the source's once-per-step updates.",
        "`s3`, `s3-keep`, `s3-active` at their built-in sizes.",
    )


if __name__ == "__main__":
    print(make(out_dir(sys.argv), environ_work()).markdown())
