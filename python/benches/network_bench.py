"""A 10⁵-bar network solved from Python and from Rust, in one process.

The network is the lattice of ``monolayer._native.lattice_solve_native``:
``side × side`` nodes of a triangular lattice, bars 4 % short of their
length (pre-stressed), the left column pinned, the right one pulled. From
Python it is built from numpy arrays (``Network.add_bars`` …) and solved
with ``Network.solve``, positions, tensions and reactions returned as
arrays; from Rust it is built by Rust code and solved alone. Both times
count building the system (pattern, ordering, symbolic analysis) and the
Newton solve; the runs alternate, and the medians are compared.

    python python/benches/network_bench.py [--side 183] [--repeats 5]
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import monolayer
from monolayer import _native

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_network import lattice  # noqa: E402  (the same lattice the tests check)


def from_python(side):
    started = time.perf_counter()
    net = lattice(side)
    sol = net.solve()
    _ = (sol.positions, sol.tensions, sol.reactions)
    return time.perf_counter() - started, net.n_bars, sol.iterations


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--side", type=int, default=183, help="nodes per side (183: 99 k bars)")
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args()
    python, rust = [], []
    for _ in range(a.repeats):
        seconds, bars, iterations = from_python(a.side)
        python.append(seconds)
        rust_bars, rust_seconds, rust_iterations = _native.lattice_solve_native(a.side)
        rust.append(rust_seconds)
        assert (rust_bars, rust_iterations) == (bars, iterations), "the same network, the same solve"
    mp, mr = statistics.median(python), statistics.median(rust)
    print(f"network: {a.side}² = {a.side**2} nodes, {bars} bars, {iterations} Newton iterations")
    print(f"from Python (numpy arrays in, arrays out): median {mp:.3f} s of {a.repeats}: {', '.join(f'{t:.3f}' for t in python)}")
    print(f"from Rust alone:                           median {mr:.3f} s of {a.repeats}: {', '.join(f'{t:.3f}' for t in rust)}")
    print(f"Python / Rust = {mp / mr:.3f}")


if __name__ == "__main__":
    main()
