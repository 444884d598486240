#!/usr/bin/env python3
"""Python binding overhead: the same calls from Python and from C++ (bench_binding), in
microseconds per call, medians of repeated runs, printed side by side.

    PYTHONPATH=build/bench/python python3 bench/python_bench.py build/bench/bench_binding

Cases (executor and workspaces reused, all CPUs): Harris on 64x64 (the call overhead), an
empty managed-loop frame (Python: parvis.Loop.push with a PythonKernel that does nothing, so
the GIL hand-over and the Python call are in it; C++: PacedLoop::Push with a kernel that does
nothing), and the kernels on 640x480 (the bundled Tsukuba pair tiled 2x2 and cropped).
"""
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import parvis

SOURCE = Path(__file__).resolve().parents[1]


def median_us(fn, calls, repetitions=5):
    fn()  # warm-up: workspaces sized, pages touched
    times = []
    for _ in range(repetitions):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(times)


def cpp_medians(binary, repetitions):
    out = subprocess.run([binary, f"--benchmark_repetitions={repetitions}",
                          "--benchmark_report_aggregates_only=true", "--benchmark_format=json"],
                         check=True, capture_output=True, text=True).stdout
    res = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            unit = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}[b["time_unit"]]
            res[b["run_name"].replace("/real_time", "")] = b["real_time"] * unit
    return res


def main():
    binary = sys.argv[1] if len(sys.argv) > 1 else str(SOURCE / "build/bench/bench_binding")
    reps = 5
    cpp = cpp_medians(binary, reps)
    left = parvis.read_image(str(SOURCE / "data/middlebury/tsukuba/left.png"), "rgb")
    right = parvis.read_image(str(SOURCE / "data/middlebury/tsukuba/right.png"), "rgb")
    big_l = np.ascontiguousarray(np.tile(left, (2, 2, 1))[:480, :640])
    big_r = np.ascontiguousarray(np.tile(right, (2, 2, 1))[:480, :640])
    ex = parvis.Executor()
    # Grey as the C++ benchmark makes it (RgbToGrey), once, outside the timing.
    gl, gr = parvis.rgb_to_grey(big_l), parvis.rgb_to_grey(big_r)
    g64 = np.ascontiguousarray(gl[:64, :64])

    null = parvis.PythonKernel(lambda a, b: None)
    loop = parvis.Loop(null, target_fps=1e6, policy="fixed", threads=1, frequency_knob=False)

    rows = [
        ("harris 64x64", "BM_Harris/64x64", lambda: parvis.harris(g64, executor=ex), 2000),
        ("empty loop frame 64x64", "BM_EmptyLoopFrame", lambda: loop.push(g64), 2000),
        ("harris 640x480", "BM_Harris/640x480", lambda: parvis.harris(gl, executor=ex), 50),
        ("ssd 640x480 D64", "BM_Ssd/640x480",
         lambda: parvis.stereo_ssd(gl, gr, num_disparities=64, executor=ex), 10),
        ("cvf 640x480 D32", "BM_Cvf/640x480",
         lambda: parvis.stereo_cvf(big_l, big_r, num_disparities=32, executor=ex), 2),
        ("hog 640x480", "BM_Hog/640x480", lambda: parvis.hog_detect(big_l, executor=ex), 5),
    ]
    load = os.getloadavg()[0]
    print(f"parvis {parvis.__version__}, SIMD {parvis.simd_target()}, {ex.threads} threads, "
          f"{parvis.available_cpus()} CPUs, load average {load:.2f} at start; "
          f"medians of {reps} runs")
    print(f"{'case':26s} {'C++ us':>12s} {'Python us':>12s} {'diff us':>9s} {'Python/C++':>10s}")
    for name, key, fn, calls in rows:
        py = median_us(fn, calls, reps)
        c = cpp[key]
        print(f"{name:26s} {c:12.2f} {py:12.2f} {py - c:9.2f} {py / c:10.3f}")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
