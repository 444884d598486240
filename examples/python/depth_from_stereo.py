#!/usr/bin/env python3
"""Depth (disparity) from a rectified stereo pair, shown as a matplotlib figure.

    python3 examples/python/depth_from_stereo.py data/middlebury/tsukuba --max-disp 16 -o depth.png

Reads LEFT/left.png and right.png, runs CVF (parvis.stereo_cvf) and SSD-LR for comparison, and
saves (or, without -o, shows) the pair and both disparity maps.
"""
import argparse
import time
from pathlib import Path

import matplotlib
import numpy as np

import parvis


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="folder with left.png and right.png")
    ap.add_argument("--max-disp", type=int, default=16, help="disparities 0..N-1")
    ap.add_argument("-o", "--out", type=Path, help="write the figure here instead of showing it")
    args = ap.parse_args()
    if args.out:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    left = parvis.read_image(str(args.folder / "left.png"), "rgb")
    right = parvis.read_image(str(args.folder / "right.png"), "rgb")
    ex = parvis.Executor()  # all CPUs; reused buffers from call to call
    t0 = time.perf_counter()
    cvf = parvis.stereo_cvf(left, right, num_disparities=args.max_disp, executor=ex)
    t1 = time.perf_counter()
    ssd = parvis.stereo_ssd(left, right, num_disparities=args.max_disp, lr_check=True, executor=ex)
    t2 = time.perf_counter()
    print(f"{left.shape[1]}x{left.shape[0]}, {args.max_disp} disparities, {ex.threads} threads, "
          f"{parvis.simd_target()}: CVF {1e3 * (t1 - t0):.1f} ms, SSD-LR {1e3 * (t2 - t1):.1f} ms")

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.5))
    axes[0].imshow(left)
    axes[0].set_title("left")
    for ax, d, name in ((axes[1], cvf, "CVF"), (axes[2], ssd, "SSD-LR")):
        im = ax.imshow(d, cmap="jet", vmin=0, vmax=args.max_disp - 1)
        ax.set_title(f"{name} disparity (px)")
        fig.colorbar(im, ax=ax, fraction=0.046)
    for ax in axes:
        ax.axis("off")
    fig.tight_layout()
    if args.out:
        fig.savefig(args.out, dpi=80)
        print(f"wrote {args.out}")
    else:
        plt.show()
    assert np.isfinite(cvf).all()


if __name__ == "__main__":
    main()
