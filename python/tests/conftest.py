"""Fixtures of the parvis module tests (python/tests, run by CTest as python_tests).

The CLI, the source tree and the shared data come from the environment CTest sets
(PARVIS_CLI, PARVIS_SOURCE_DIR, PARVIS_SHARED_DATA_DIR); run by hand:
  PYTHONPATH=build/ci/python PARVIS_CLI=build/ci/parvis python3 -m pytest python/tests
"""
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import parvis

SOURCE_DIR = Path(os.environ.get("PARVIS_SOURCE_DIR", Path(__file__).resolve().parents[2]))
CLI = os.environ.get("PARVIS_CLI", str(SOURCE_DIR / "build" / "ci" / "parvis"))
SHARED = Path(os.environ.get("PARVIS_SHARED_DATA_DIR", SOURCE_DIR.parent / "shared" / "data"))
BUNDLED_PAIR = SOURCE_DIR / "data" / "middlebury" / "tsukuba"


def shared_scenes():
    """The Middlebury scenes of the shared data, or [] without it (those tests then skip)."""
    root = SHARED / "middlebury2001_2003"
    return sorted(p for p in root.iterdir() if (p / "left.png").exists()) if root.is_dir() else []


def run_cli(*args):
    """Runs the parvis CLI; returns its stdout (raises with stderr on a non-zero exit)."""
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise AssertionError(f"parvis {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr}")
    return r.stdout


def run_cli_json(*args):
    return json.loads(run_cli(*args, "--json"))


@pytest.fixture(scope="session")
def pair():
    """The bundled Tsukuba pair as read by parvis (HxWx3 uint8)."""
    return (parvis.read_image(str(BUNDLED_PAIR / "left.png")),
            parvis.read_image(str(BUNDLED_PAIR / "right.png")))


@pytest.fixture(scope="session")
def grey_pair(pair):
    return tuple(np.ascontiguousarray(
        np.round(p[..., 0] * 0.299 + p[..., 1] * 0.587 + p[..., 2] * 0.114).astype(np.uint8))
        for p in pair)
