"""Fig. 4.17 (and 4.18): stress relaxation of the hybrid network (S8: a
power-law nodal network and a double-branched vertex network, power law ∥
elastic, held at 10 % stretch for 60 s) — its reaction against time, with
power laws fitted before and after 20 s — and the source's single element
(one power-law bar, k = 0.011, γ = 1000, ε_c = 0.005, n = 6.4) held at the
same stretch, against its own fitted power law.

    python python/examples/gallery/fig_4_17.py [OUT_DIR]
"""

import sys

import matplotlib.pyplot as plt
import numpy as np

import monolayer
from _gallery import Section, attempt, column, environ_work, out_dir, save

#: The time dividing the two phases the source describes (s).
SPLIT = 20.0

#: The source's single element (docs/MODEL.md §10, S8).
SINGLE = {"k": 0.011, "gamma": 1000.0, "eps_c": 0.005, "n": 6.4}


def power_fit(t, r, lo, hi):
    """``(b, c)`` of ``r ≈ c t^b`` fitted in log–log over ``lo ≤ t ≤ hi``,
    and the largest relative misfit there."""
    keep = (t >= lo) & (t <= hi) & (r > 0)
    b, logc = np.polyfit(np.log(t[keep]), np.log(r[keep]), 1)
    fit = np.exp(logc) * t[keep] ** b
    return float(b), float(np.exp(logc)), float(np.max(np.abs(r[keep] / fit - 1)))


def single_element(stretch, dt, theta, steps):
    """The single bar of unit length stretched by ``stretch`` in one step of
    ``dt``, then held ``steps`` steps: ``(t, tension)``."""
    net = monolayer.Network(np.array([[0.0, 0.0], [1.0, 0.0]]))
    net.add_bars([[0, 1]], law="power", **SINGLE)
    net.fix([0])
    net.set_time_step(dt, theta)
    t, tension = [], []
    for k in range(steps + 1):
        if k == 0:
            net.fix([1, 1], components=[0, 1], values=[1.0 + stretch, 0.0])
        sol = net.solve()
        net.commit()
        t.append((k + 1) * dt)
        tension.append(float(sol.tensions[0]))
    return np.array(t), np.array(tension)


def make(out, work):
    o = attempt("s8", work, "S8 hybrid network")
    if o.failed:
        raise RuntimeError(f"Fig. 4.17: {o.legend()}: {o.cause}")
    scene = monolayer.scene_file("s8")
    import tomllib

    spec = tomllib.loads(scene)
    dt, theta = spec["tissue"]["dt"], spec["tissue"]["theta"]
    stretch, hold = spec["loading"]["stretch"], spec["loading"]["hold_steps"]
    t, r = column(o.series, "time"), column(o.series, "reaction")
    early, late = power_fit(t, r, t[0], SPLIT), power_fit(t, r, SPLIT, t[-1])
    ts, rs = single_element(stretch, dt, theta, hold)
    whole = power_fit(ts, rs, ts[0], ts[-1])
    first, last = power_fit(ts, rs, ts[0], 1.0), power_fit(ts, rs, 30.0, ts[-1])

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    axes[0].plot(t, r, color="C0", label="S8 network")
    axes[0].set_xlabel("time t (s)")
    axes[0].set_ylabel("reaction R_x (E/ℓ)")
    axes[0].set_title("S8: the hybrid network held at 10 % stretch", fontsize=10)
    axes[1].loglog(t, r, color="C0", label="S8 network")
    for (b, c, _), (lo, hi), colour in ((early, (t[0], SPLIT), "C1"), (late, (SPLIT, t[-1]), "C2")):
        tt = np.geomspace(lo, hi, 20)
        axes[1].loglog(tt, c * tt**b, ls="--", color=colour, label=f"fit {lo:.2g}–{hi:.0f} s: t^{b:.3f}")
    axes[1].axvline(SPLIT, color="grey", lw=0.6)
    axes[1].set_xlabel("time t (s)")
    axes[1].set_title("the same, log–log, with power laws fitted", fontsize=10)
    axes[2].loglog(ts, rs, color="C3", label="single element")
    tt = np.geomspace(ts[0], ts[-1], 20)
    axes[2].loglog(tt, whole[1] * tt ** whole[0], ls="--", color="k", label=f"power law t^{whole[0]:.3f}")
    axes[2].set_xlabel("time t (s)")
    axes[2].set_ylabel("bar tension (E/ℓ)")
    axes[2].set_title("Fig. 4.18: one power-law bar (k = 0.011, n = 6.4)", fontsize=10)
    for ax in axes:
        ax.grid(True, color="0.9", which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, out / "fig_4_17.png")
    at = float(np.interp(SPLIT, t, r))
    ours = (
        f"the network's reaction falls from {r[0]:.5f} E/ℓ at t = {t[0]:g} s to {at:.5f} at {SPLIT:g} s "
        f"({100 * (r[0] - at) / (r[0] - r[-1]):.0f} % of its whole fall) and {r[-1]:.5f} at {t[-1]:g} s. Fitted "
        f"power laws: t^{early[0]:.3f} before {SPLIT:g} s (largest misfit {100 * early[2]:.1f} %), t^{late[0]:.3f} "
        f"after (misfit {100 * late[2]:.2f} %). The single element relaxes from {rs[0]:.5f} to {rs[-1]:.5f} E/ℓ, "
        f"following t^{whole[0]:.3f} over the whole {ts[-1]:g} s within {100 * whole[2]:.1f} %."
    )
    flatter = abs(late[0]) < abs(early[0])
    return Section(
        "4.17",
        "biphasic stress relaxation of the hybrid network (and Fig. 4.18, the single element)",
        "fig_4_17.png",
        "S8, the hybrid network on a fixed topology held stretched, power-law nodal bars and double-branched vertex "
        "bars (power law ∥ elastic) with the source's fit (k_D = 0.0049, γ_D = 450, ε_cD = 0.004, k_V1 = 0.0008, "
        "γ_V1 = 0.15, ε_cV1 = 0.03, k_V2 = 0.004, n = 4): biphasic relaxation, a power law over the first ~20 s, "
        "then a plateau; the single element (k = 0.011, γ = 1000, ε_c = 0.005, n = 6.4) follows the power law "
        "(Fig. 4.18).",
        ours,
        (
            f"the second phase is flatter (exponent {late[0]:.3f} against {early[0]:.3f}) but still falling, "
            f"{100 * (at - r[-1]) / at:.1f} % from {SPLIT:g} to {t[-1]:g} s, so \"plateau\" is a slower decay here; "
            if flatter
            else f"not biphasic as the source's: the exponent after {SPLIT:g} s ({late[0]:.3f}) is not flatter than "
            f"before ({early[0]:.3f}); "
        )
        + (
            f"the single element does not follow one power law here: its log–log slope is {first[0]:.4f} up to "
            f"1 s and {last[0]:.3f} after 30 s (misfit of one power law over the whole hold {100 * whole[2]:.1f} %); "
            if whole[2] > 0.02
            else ""
        )
        + "the source's experimental relaxation curve is not overlaid (we do not have it); 1 T = 1 s (docs/SCENES.md: "
        "the stress relaxation reads T as seconds). The single element is built from the public `monolayer.Network` "
        "(one bar, stretched in one step of the scene's Δt and θ, then held), not a scene.",
        "`s8` at its built-in size (10 % stretch in one step, held 240 steps of 0.25 s); the single bar with "
        "`monolayer.Network`.",
    )


if __name__ == "__main__":
    print(make(out_dir(sys.argv), environ_work()).markdown())
