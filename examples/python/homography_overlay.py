#!/usr/bin/env python3
"""Homography between two images and an overlay of image 1 warped onto image 2.

    python3 examples/python/homography_overlay.py tests/data/oxford/boat_img1_crop.png \
        tests/data/oxford/boat_img2_crop.png -o overlay.png

parvis.register_images finds the homography (features, matching, P-RANSAC, verification);
the warp is plain numpy (bilinear, inverse mapping), the overlay a 50 % blend.
"""
import argparse
from pathlib import Path

import numpy as np

import parvis


def warp(image, H, shape):
    """image (HxW) mapped by H into an output of `shape`: out(p) = image(H^-1 p), bilinear."""
    h, w = shape
    ys, xs = np.mgrid[0:h, 0:w]
    q = np.linalg.inv(H) @ np.stack([xs.ravel(), ys.ravel(), np.ones(h * w)])
    x, y = q[0] / q[2], q[1] / q[2]
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    inside = (x0 >= 0) & (y0 >= 0) & (x0 < image.shape[1] - 1) & (y0 < image.shape[0] - 1)
    x0, y0, fx, fy = x0[inside], y0[inside], (x - np.floor(x))[inside], (y - np.floor(y))[inside]
    img = image.astype(np.float64)
    v = (img[y0, x0] * (1 - fx) * (1 - fy) + img[y0, x0 + 1] * fx * (1 - fy)
         + img[y0 + 1, x0] * (1 - fx) * fy + img[y0 + 1, x0 + 1] * fx * fy)
    out = np.zeros(h * w)
    out[inside] = v
    return out.reshape(h, w), inside.reshape(h, w)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("image1", type=Path)
    ap.add_argument("image2", type=Path)
    ap.add_argument("-o", "--out", type=Path, default=Path("overlay.png"))
    args = ap.parse_args()
    a = parvis.read_image(str(args.image1), "grey")
    b = parvis.read_image(str(args.image2), "grey")
    H, inliers, stats = parvis.register_images(a, b)
    if H is None:
        raise SystemExit(f"no homography: {stats['rejection']}: {stats['rejected_reason']}")
    print(f"{stats['features1']} / {stats['features2']} features, {stats['matches']} matches, "
          f"{int(inliers.sum())} inliers; H =\n{np.array2string(H, precision=4)}")
    warped, inside = warp(a, H, b.shape)
    overlay = np.stack([b, b, b], axis=-1).astype(np.float64)
    overlay[..., 0] = np.where(inside, 0.5 * overlay[..., 0] + 0.5 * warped, overlay[..., 0])
    parvis.write_png(str(args.out), np.clip(np.round(overlay), 0, 255).astype(np.uint8))
    err = np.abs(warped - b)[inside].mean()
    print(f"mean |warped - image2| over the overlap: {err:.1f} grey levels; wrote {args.out}")


if __name__ == "__main__":
    main()
