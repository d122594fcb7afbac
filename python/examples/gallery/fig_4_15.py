"""Fig. 4.15: the wounded-area ratio r_A(t) of S7 in minutes after the
ablation, with no remodelling, the full and the split Equilibrium-Preserving
Map; then the same three with the nodal network's stiffness ×1e-6
("No-Delaunay") and with the vertex network's ×1e-6 ("No-vertex"). A
variant that fails is drawn up to its last converged step and labelled so;
a remodelled No-Delaunay run that fails with the scene's in-step
remodelling is tried once more with per-step remodelling (the source's).

    python python/examples/gallery/fig_4_15.py [OUT_DIR]
"""

import sys

import matplotlib.pyplot as plt
import numpy as np

from _gallery import MINUTES_PER_UNIT, Section, attempt, column, environ_work, out_dir, pct, save
from _wound import closure_time, wound_curve

MAPS = [("no remodelling", "s7-fixed"), ("full EPM", "s7-full"), ("split EPM", "s7")]

#: The stiffness of each network in the built-in S7 (k_D, k_V), scaled by
#: the variants.
K_NODAL, K_VERTEX, FACTOR = 0.1, 2.0, 1e-6

VARIANTS = [
    ("default", {}),
    ("No-Delaunay", {"tissue.nodal[0].k": K_NODAL * FACTOR}),
    ("No-vertex", {"tissue.vertex[0].k": K_VERTEX * FACTOR}),
]


def make(out, work):
    runs = {}
    for variant, keys in VARIANTS:
        for label, scene in MAPS:
            o = attempt(scene, work, label, overrides=keys, folder=f"{variant} {label}")
            runs[variant, label] = [o]
            if o.failed and scene != "s7-fixed":
                per_step = {**keys, "tissue.remodel_events": "per-step"}
                runs[variant, label].append(
                    attempt(scene, work, f"{label}, per-step remodelling", overrides=per_step,
                            folder=f"{variant} {label} per-step")
                )
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.3), sharey=True)
    curves = {}
    for ax, (variant, keys) in zip(axes, VARIANTS):
        for k, (label, _) in enumerate(MAPS):
            for n, o in enumerate(runs[variant, label]):
                t, r = wound_curve(ax, o, color=f"C{k}", ls=["-", ":"][n], lw=1.8 - 0.4 * k)
                curves[variant, o.label] = (t, r, o)
        what = "" if not keys else ", ".join(f"{key} = {v:g}" for key, v in keys.items())
        ax.set_title(f"{variant}" + (f" ({what})" if what else ""), fontsize=9)
        ax.axhline(100, color="grey", lw=0.6)
        ax.set_xlabel(f"time since the ablation (min; 1 T = {MINUTES_PER_UNIT:g} min)")
        ax.grid(True, color="0.9")
        ax.legend(fontsize=7.5)
    axes[0].set_ylabel("wounded-area ratio r_A (%)")
    fig.tight_layout()
    save(fig, out / "fig_4_15.png")

    def describe(variant, label):
        t, r, o = curves[variant, label]
        if not len(r):
            return f"{o.legend()}: no wounded step"
        close = closure_time(t, r)
        text = (
            f"{o.legend()}: peak {pct(r.max())} at {t[int(np.argmax(r))]:.2f} min, "
            + (f"below 50 % at {close:.2f} min, " if close is not None else "never below 50 %, ")
            + f"last {pct(r[-1])} at {t[-1]:.2f} min"
        )
        return text

    ours = []
    for variant, _ in VARIANTS:
        ours.append(f"*{variant}* — " + "; ".join(describe(variant, o.label) for label, _ in MAPS
                                                   for o in runs[variant, label]) + ".")
    failed = [(v, o) for (v, _), os in runs.items() for o in os if o.failed]
    # what the variants do to the closure, at the last time both curves reach
    compare = []
    for variant in ("No-Delaunay", "No-vertex"):
        for label, _ in MAPS:
            t0, r0, _ = curves["default", label]
            t1, r1, o1 = curves[variant, label]
            if len(r1):
                k = min(len(r0), len(r1)) - 1
                compare.append(f"{variant}, {label}: r_A {pct(r1[k])} against {pct(r0[k])} at {t1[k]:.2f} min")
    closes = [closure_time(*curves["default", label][:2]) for label, _ in MAPS]
    closes = [c for c in closes if c is not None]
    open_v = [label for label, _ in MAPS if len(curves["No-vertex", label][1])
              and closure_time(*curves["No-vertex", label][:2]) is None]
    differs = (
        (f"No-vertex: with {', '.join(open_v)} the wound never falls below 50 % in the "
         f"{curves['No-vertex', open_v[0]][0][-1]:.2f} min simulated (last r_A "
         f"{pct(curves['No-vertex', open_v[0]][1][-1])}): closure does not just slow, it stops. " if open_v else "")
        + "The source's claims, at the last time both curves reach: " + "; ".join(compare) + ". "
        + ("Failed (drawn to their last converged step, never hidden): "
           + "; ".join(f"{v} {o.legend()} — {': '.join(o.cause.split(': ')[:2])}" for v, o in failed) + ". " if failed else "")
        + f"Time: 1 T = {MINUTES_PER_UNIT:g} min, the code's reading of the wound scene's unit (docs/SCENES.md; the "
        f"source gives no Δt, docs/MODEL.md §12.4), so r_A falls below 50 % within {max(closes):.2f} min of the "
        "ablation here, where the source's wound closes over ~20 min; the source's experimental data are not overlaid (we do not have them)."
    )
    return Section(
        "4.15",
        "r_A(t): three maps, No-Delaunay and No-vertex",
        "fig_4_15.png",
        "S7's wounded-area ratio r_A(t) = A_wound(t)/A_wound(t_ablation) in minutes, with no remodelling, the "
        "full and the split EPM: recoil above 100 %, then closure over ~20 min; with the nodal network ×1e-6 "
        "(No-Delaunay) closure barely changes, with the vertex network ×1e-6 (No-vertex) it slows dramatically.",
        " ".join(ours),
        differs,
        "`s7-fixed`, `s7-full`, `s7`, each as built in, with `--set 'tissue.nodal[0].k=1e-7'` and with "
        "`--set 'tissue.vertex[0].k=2e-6'`; a remodelled variant that fails again with "
        "`--set tissue.remodel_events=per-step`.",
    )


if __name__ == "__main__":
    print(make(out_dir(sys.argv), environ_work()).markdown())
