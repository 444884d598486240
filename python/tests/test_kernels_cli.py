"""Every kernel from Python equals the CLI (the C++ API behind it) bit for bit: on the bundled
pair always, on every shared Middlebury scene when ../shared/data is there."""
import json

import numpy as np
import pytest

import parvis
from conftest import BUNDLED_PAIR, SHARED, run_cli, run_cli_json, shared_scenes

SCENES = [BUNDLED_PAIR] + shared_scenes()
STEREO = [  # CLI method, Python call
    ("cvf", lambda l, r, d: parvis.stereo_cvf(l, r, num_disparities=d)),
    ("ssd", lambda l, r, d: parvis.stereo_ssd(l, r, num_disparities=d)),
    ("ssd-mw5", lambda l, r, d: parvis.stereo_ssd(l, r, num_disparities=d, multi_window=True)),
    ("ssd-lr", lambda l, r, d: parvis.stereo_ssd(l, r, num_disparities=d, lr_check=True)),
]


def max_disp_of(scene):
    meta = scene / "meta.json"
    if meta.exists():
        m = json.loads(meta.read_text())
        for key in ("max_disp", "num_disparities", "ndisp"):
            if key in m:
                return int(m[key])
    return 16


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.name)
@pytest.mark.parametrize("method,call", STEREO, ids=[m for m, _ in STEREO])
def test_stereo_equals_cli(tmp_path, scene, method, call):
    d = max_disp_of(scene)
    out = tmp_path / "d.pfm"
    run_cli("stereo", scene / "left.png", scene / "right.png", "--method", method,
            "--max-disp", d, "--out-pfm", out)
    cli = parvis.read_image(str(out))
    left = parvis.read_image(str(scene / "left.png"), "rgb")
    right = parvis.read_image(str(scene / "right.png"), "rgb")
    ours = call(left, right, d)
    assert ours.dtype == np.float32 and ours.shape == cli.shape
    np.testing.assert_array_equal(ours, cli)


def harris_images():
    imgs = [BUNDLED_PAIR / "left.png"]
    oxford = SHARED / "oxford"
    if oxford.is_dir():
        imgs += sorted(oxford.glob("*/img1.*"))[:4]
    return imgs


@pytest.mark.parametrize("image", harris_images(), ids=lambda p: f"{p.parent.name}/{p.name}")
@pytest.mark.parametrize("window", [3, 5])
def test_harris_equals_cli(image, window):
    cli = run_cli_json("harris", image, "--window", window)
    grey = parvis.read_image(str(image), "any")
    corners = parvis.harris(grey, window=window)
    expected = np.array([[c["x"], c["y"], c["response"]] for c in cli["corners"]]).reshape(-1, 3)
    np.testing.assert_array_equal(corners, expected)


def test_register_images_equals_cli(pair):
    cli = run_cli_json("homography", BUNDLED_PAIR / "left.png", BUNDLED_PAIR / "right.png")
    H, mask, stats = parvis.register_images(*pair)
    assert cli["found"] and H is not None
    np.testing.assert_array_equal(H.ravel(), np.array(cli["H"]))
    assert stats["inliers"] == cli["inliers"] == int(mask.sum())
    assert stats["matches"] == cli["correspondences"] == mask.size
    assert (stats["features1"], stats["features2"]) == (cli["features1"], cli["features2"])


def test_homography_from_correspondences_equals_cli(tmp_path):
    rng = np.random.default_rng(7)
    H = np.array([[1.02, 0.03, 5.0], [-0.02, 0.98, -3.0], [1e-4, -5e-5, 1.0]])
    p1 = rng.uniform(0, 400, (300, 2)).astype(np.float32)
    q = np.c_[p1.astype(np.float64), np.ones(len(p1))] @ H.T
    p2 = (q[:, :2] / q[:, 2:]).astype(np.float32)
    p2[::4] = rng.uniform(0, 400, (len(p2[::4]), 2))  # a quarter outliers
    p2[1::4] += rng.normal(0, 0.5, (len(p2[1::4]), 2)).astype(np.float32)
    csv = tmp_path / "m.csv"
    # %.9g keeps every float32 exactly, so the CLI reads the same numbers.
    csv.write_text("x1,y1,x2,y2\n" + "".join(
        f"{a:.9g},{b:.9g},{c:.9g},{d:.9g}\n" for (a, b), (c, d) in zip(p1, p2)))
    cli = run_cli_json("homography", "--matches", csv, "--seed", 3)
    ours, mask, stats = parvis.homography(p1, p2, seed=3)
    np.testing.assert_array_equal(ours.ravel(), np.array(cli["H"]))
    assert stats["inliers"] == cli["inliers"] == int(mask.sum())
    assert mask.dtype == np.bool_ and mask.shape == (300,)
    assert not mask[::4].any() or mask[::4].mean() < 0.1  # the outliers are found out


def people_images():
    people = SHARED / "people"
    imgs = sorted(people.glob("*.jpg"))[:3] if people.is_dir() else []
    return imgs or [BUNDLED_PAIR / "left.png"]


@pytest.mark.parametrize("image", people_images(), ids=lambda p: p.name)
def test_hog_equals_cli(image):
    cli = run_cli_json("detect", image)
    rgb = parvis.read_image(str(image), "rgb")
    boxes, scores = parvis.hog_detect(rgb)
    expected = np.array([[d["x"], d["y"], d["w"], d["h"]] for d in cli["detections"]]).reshape(-1, 4)
    np.testing.assert_array_equal(boxes, expected)
    np.testing.assert_array_equal(scores, np.array([d["score"] for d in cli["detections"]]))


def test_some_people_are_found():
    images = [p for p in people_images() if p.suffix == ".jpg"]
    if not images:
        pytest.skip("parvis: needs the shared data: people/")
    counts = [len(parvis.hog_detect(parvis.read_image(str(p), "rgb"))[0]) for p in images]
    assert sum(counts) > 0
