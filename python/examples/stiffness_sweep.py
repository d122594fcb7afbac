"""A sweep from Python: S5's reaction–extension curve for several ratios of
nodal to vertex stiffness k_D / k_V, one comparison plot. Each run is a
call; spread them with joblib, Dask or Ray as you would any function (here
two threads: the runs release the GIL).

    python python/examples/stiffness_sweep.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from joblib import Parallel, delayed  # noqa: E402

import monolayer  # noqa: E402

K_VERTEX = 0.1
RATIOS = [1, 3, 10, 30]


def stretch(ratio):
    keys = {"tissue.nodal[0].k": ratio * K_VERTEX, "tissue.vertex[0].k": K_VERTEX}
    return ratio, monolayer.run("s5", overrides=keys, progress=False).series


def main(out):
    out.mkdir(parents=True, exist_ok=True)
    runs = Parallel(n_jobs=2, backend="threading")(delayed(stretch)(r) for r in RATIOS)
    fig, ax = plt.subplots(figsize=(6, 4))
    for ratio, s in runs:
        ax.plot(s["u_x"], s["reaction"], marker=".", markevery=10, label=f"$k_D/k_V$ = {ratio}")
    ax.set_xlabel("extension $u_x$ [ℓ]")
    ax.set_ylabel("reaction $R_x$ [E/ℓ]")
    ax.set_title("S5: stiffness ratio sweep")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "stiffness_sweep.png", dpi=150)
    for ratio, s in runs:
        print(f"k_D/k_V = {ratio:>3}: final reaction {s['reaction'].iloc[-1]:.6f}")
    print(f"wrote {out / 'stiffness_sweep.png'}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/python-examples"))
