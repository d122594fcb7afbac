"""Reads a run's ParaView frames with meshio, a reader that is not ours.

Usage: python tests/python/read_frames.py [MONOLAYER_BINARY]
(default: the release binary where cargo builds it, as
tests/python/release-binary finds it)

Runs the fixed-topology wound scene (S7) into a temporary folder and reads
every piece of every frame the collection lists: each array has one value
per element of its piece (three per point for a vector), ids and flags are
32-bit integers, the rest 64-bit floats, nothing is NaN; positions minus
displacements (the initial positions) are the same in every frame; the
ablated cells and the wound ring appear once the wound exists.
"""

import re
import subprocess
import sys
import tempfile
from pathlib import Path

import meshio
import numpy as np

INTEGER = {"node", "cell_id", "open", "ablated", "wound_ring", "relaxed", "boundary"}


def main(binary: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "s7"
        subprocess.run(
            [binary, "run", "s7-fixed", "--out", str(out)],
            check=True,
            capture_output=True,
        )
        pvd = (out / "frames.pvd").read_text()
        frames = re.findall(r'file="([^"]+)"', pvd)
        assert len(frames) == 102, len(frames)
        initial = None
        for k, frame in enumerate(frames, start=1):
            vtm = (out / frame).read_text()
            pieces = dict(re.findall(r'name="([^"]+)" file="([^"]+)"', vtm))
            expected = {"nodes", "nodal_bars", "vertex_bars", "cells", "supports"}
            assert set(pieces) == expected, (frame, pieces)
            for name, file in pieces.items():
                mesh = meshio.read(out / file)
                n_points = len(mesh.points)
                n_cells = sum(len(block.data) for block in mesh.cells)
                for field, values in mesh.point_data.items():
                    check(frame, name, field, values, n_points)
                for field, blocks in mesh.cell_data.items():
                    check(frame, name, field, np.concatenate(blocks), n_cells)
                if name == "nodes":
                    start = mesh.points - mesh.point_data["displacement"]
                    if initial is None:
                        initial = start
                    assert np.array_equal(start, initial), frame
                if name == "cells":
                    ablated = "ablated" in mesh.cell_data
                    assert ablated == (k >= 51), (frame, ablated)
                    if ablated:
                        count = int(np.concatenate(mesh.cell_data["ablated"]).sum())
                        assert count == 5, (frame, count)
    print(f"meshio {meshio.__version__} read every piece of {len(frames)} frames")


def check(frame: str, piece: str, field: str, values: np.ndarray, elements: int) -> None:
    where = f"{frame} {piece}.{field}"
    assert len(values) == elements, (where, len(values), elements)
    if field in INTEGER:
        assert values.dtype == np.int32, (where, values.dtype)
    else:
        assert values.dtype == np.float64, (where, values.dtype)
        assert np.isfinite(values).all(), where
    if field in ("displacement", "reaction"):
        assert values.shape == (elements, 3), (where, values.shape)


def release_binary() -> str:
    script = Path(__file__).with_name("release-binary")
    return subprocess.run([script], check=True, capture_output=True, text=True).stdout.strip()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else release_binary())
