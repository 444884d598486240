"""The Python examples (examples/python/) run on the bundled data, as the README shows them."""
import os
import subprocess
import sys

from conftest import SOURCE_DIR

EXAMPLES = SOURCE_DIR / "examples" / "python"


def run_example(name, *args):
    env = dict(os.environ, MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, str(EXAMPLES / name), *map(str, args)],
                       capture_output=True, text=True, timeout=300, env=env, cwd=SOURCE_DIR)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_depth_from_stereo(tmp_path):
    out = run_example("depth_from_stereo.py", "data/middlebury/tsukuba", "--max-disp", 16,
                      "-o", tmp_path / "depth.png")
    assert "CVF" in out and (tmp_path / "depth.png").stat().st_size > 10000


def test_managed_loop():
    out = run_example("managed_loop.py", "data/middlebury/tsukuba", "--target-fps", 30,
                      "--frames", 20)
    lines = out.splitlines()
    assert sum(line.startswith("frame ") for line in lines) == 20
    assert lines[-1].startswith("achieved ") and "target of 30.0" in lines[-1]


def test_homography_overlay(tmp_path):
    out = run_example("homography_overlay.py", "tests/data/oxford/boat_img1_crop.png",
                      "tests/data/oxford/boat_img2_crop.png", "-o", tmp_path / "overlay.png")
    assert "inliers" in out and (tmp_path / "overlay.png").exists()
