"""The managed loop from Python: frames from a Python iterator, a per-frame callback, the
kernel's results equal the direct call, the trace, drops, and errors raised where they began."""
import csv

import numpy as np
import pytest

import parvis


def test_run_loop_equals_the_direct_call(pair, tmp_path):
    left, right = pair
    kernel = parvis.CvfKernel(num_disparities=16)
    seen = []

    def on_frame(record, k):
        assert k is kernel
        seen.append((record, k.disparity()))

    trace = tmp_path / "t.csv"
    frames = ((left, right) for _ in range(4))  # a generator, as a camera reader would be
    summary = parvis.run_loop(kernel, frames, target_fps=1000, policy="fixed", threads=2,
                              trace=str(trace), on_frame=on_frame)
    expected = parvis.stereo_cvf(left, right, num_disparities=16)
    assert summary["frames"] == 4 and len(seen) == 4
    assert [r["frame"] for r, _ in seen] == [0, 1, 2, 3]
    for _, d in seen:
        np.testing.assert_array_equal(d, expected)
    rows = list(csv.DictReader(trace.open()))
    assert len(rows) == 4 and float(rows[0]["latency_ms"]) > 0


def test_manager_policy_runs_its_training(pair):
    grey = np.ascontiguousarray(pair[0][..., 1])
    kernel = parvis.HarrisKernel(window=5)
    loop = parvis.Loop(kernel, target_fps=200, policy="rtm", threads=2)
    records = [loop.push(grey) for _ in range(30)]
    loop.finish()
    assert any(r["training"] for r in records) and not records[-1]["training"]
    assert loop.summary["frames"] == 30
    np.testing.assert_array_equal(kernel.corners(), parvis.harris(grey, window=5))
    assert loop.notes  # this VM: no cpufreq, no power sensor, and it says so


def test_python_kernel_and_drop_oldest():
    seen = []
    kernel = parvis.PythonKernel(lambda left, right: seen.append(left))
    loop = parvis.Loop(kernel, target_fps=20, policy="fixed", threads=1, overflow="drop-oldest")
    frames = [np.full((8, 8), i, np.uint8) for i in range(10)]
    for f in frames:  # pushed far faster than 20 fps: all but the newest waiting frame drop
        loop.push(f)
    loop.finish()
    s = loop.summary
    assert s["frames"] + s["dropped_frames"] == 10 and s["dropped_frames"] >= 5
    assert seen[0][0, 0] == 0 and seen[-1][0, 0] == 9  # the first, and the newest at the end
    # Each frame fn got is its own copy: kept ones still hold their values. The first frame
    # comes twice: the loop's untimed warm-up run, then frame 0 (docs/pipeline.md).
    values = [int(f[0, 0]) for f in seen]
    assert values[:2] == [0, 0] and values[1:] == sorted(set(values[1:])), values


def test_errors_raise_where_they_began(pair):
    left, right = pair

    def boom(record, kernel):
        raise RuntimeError("stop here")

    loop = parvis.Loop(parvis.SsdKernel(num_disparities=16), target_fps=1000, policy="fixed",
                       on_frame=boom)
    with pytest.raises(RuntimeError, match="stop here"):
        loop.push(left, right)
    loop = parvis.Loop(parvis.SsdKernel(num_disparities=16), target_fps=1000, policy="fixed")
    loop.push(left, right)
    with pytest.raises(ValueError, match="frame"):
        loop.push(left[:100], right[:100])  # a frame of another size
    with pytest.raises(ValueError, match="unknown option"):
        parvis.CvfKernel(num_disparity=16)
    with pytest.raises(ValueError, match="overflow"):
        parvis.Loop(parvis.HarrisKernel(), target_fps=10, overflow="never")
    with pytest.raises(ValueError, match="target"):
        parvis.Loop(parvis.HarrisKernel(), target_fps=-3)
    with pytest.raises(TypeError):
        parvis.Loop(parvis.HarrisKernel(), target_fps=10).push(None)


def test_bgr_frames_and_registration_options(pair):
    # cv2.VideoCapture frames are BGR: color="bgr" gives the RGB results.
    left, right = pair
    kernel = parvis.CvfKernel(num_disparities=16)
    loop = parvis.Loop(kernel, target_fps=1000, policy="fixed")
    loop.push(np.ascontiguousarray(left[..., ::-1]), np.ascontiguousarray(right[..., ::-1]),
              color="bgr")
    np.testing.assert_array_equal(kernel.disparity(),
                                  parvis.stereo_cvf(left, right, num_disparities=16))
    reg = parvis.RegistrationKernel(max_features=500, seed=4, threshold_px=2.0)
    loop = parvis.Loop(reg, target_fps=1000, policy="fixed")
    loop.push(left)
    loop.push(right)
    H, _, _ = parvis.register_images(left, right, max_features=500, seed=4, threshold_px=2.0)
    np.testing.assert_array_equal(reg.homography(), H)
    with pytest.raises(ValueError, match="unknown option"):
        parvis.RegistrationKernel(max_feature=5)
