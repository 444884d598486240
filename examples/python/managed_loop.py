#!/usr/bin/env python3
"""A managed loop over a folder of frames: the run-time manager picks the cores for each frame
so the loop meets the target frame rate with as few cores as it can; prints fps vs target.

    python3 examples/python/managed_loop.py data/middlebury/tsukuba --target-fps 60 --frames 40

Every image file of FOLDER is a frame (repeated until --frames); the kernel is Harris corners.
Frames come from a Python generator; frames of a cv2.VideoCapture would do the same
(run_loop(..., color="bgr"): OpenCV's channel order).
"""
import argparse
from pathlib import Path

import parvis


def frames(folder, count):
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".png", ".jpg", ".pgm", ".ppm"))
    if not files:
        raise SystemExit(f"{folder}: no image files")
    images = [parvis.read_image(str(p), "rgb") for p in files]
    for i in range(count):
        yield images[i % len(images)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--target-fps", type=float, default=60.0)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--policy", default="rtm", help="rtm, performance, powersave, fixed, ...")
    args = ap.parse_args()

    kernel = parvis.HarrisKernel(window=5, max_corners=500)

    def on_frame(record, kernel):
        fps = 1000.0 / record["latency_ms"]
        phase = "training" if record["training"] else "steady"
        print(f"frame {record['frame']:3d}: {fps:7.1f} fps (target {record['target_fps']:.0f}), "
              f"{record['cores']} cores, {len(kernel.corners())} corners, {phase}")

    summary = parvis.run_loop(kernel, frames(args.folder, args.frames), on_frame=on_frame,
                              target_fps=args.target_fps, policy=args.policy)
    print(f"achieved {summary['achieved_fps']:.1f} fps for a target of "
          f"{summary['mean_target_fps']:.1f}; {summary['deadline_miss_percent']:.1f} % late, "
          f"{summary['mean_threads']:.2f} cores on average, {summary['train_frames']} training frames")


if __name__ == "__main__":
    main()
