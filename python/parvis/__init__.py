"""parvis: fast parallel vision kernels and a run-time manager that meets a frame-rate target
at minimum power. Contract: docs/python.md; every function's docstring has its rules."""

from ._parvis import *  # noqa: F401,F403  (the bindings; see __init__.pyi)
from ._parvis import __version__  # noqa: F401
from . import _parvis


def run_loop(kernel, frames, *, on_frame=None, color="rgb", **loop_options):
    """Runs `kernel` over every frame of `frames` in the managed loop and returns its summary.

    frames: an iterable of images (mono kernels) or (left, right) pairs (stereo kernels), e.g. a
    generator reading a folder or a cv2.VideoCapture, whose frames are BGR: color="bgr").
    on_frame(record, kernel) is called after each processed frame; loop_options are
    parvis.Loop's (target_fps, policy, threads, ...).
    """
    loop = _parvis.Loop(kernel, on_frame=on_frame, **loop_options)
    for frame in frames:
        if kernel.stereo:
            left, right = frame
            loop.push(left, right, color=color)
        else:
            loop.push(frame, color=color)
    loop.finish()
    return loop.summary
