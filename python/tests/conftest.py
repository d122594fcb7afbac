"""Shared fixtures: the command-line binary the Python results are compared
with (``MONOLAYER_CLI``, else the workspace's release build)."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli():
    path = Path(os.environ.get("MONOLAYER_CLI", ROOT / "target" / "release" / "monolayer"))
    if not path.is_file():
        pytest.fail(f"no command-line binary at {path}: build it with `cargo build --release` (or set MONOLAYER_CLI)")
    return path


@pytest.fixture(scope="session")
def run_cli(cli, tmp_path_factory):
    """Runs ``monolayer run SCENE`` into a fresh folder; returns the folder
    (or, with ``check=False``, the completed process and the folder)."""

    def run(*args, check=True):
        out = tmp_path_factory.mktemp("cli")
        p = subprocess.run([str(cli), "run", *args, "--out", str(out)], capture_output=True, text=True)
        if check:
            assert p.returncode == 0, p.stderr
            return out
        return p, out

    return run
