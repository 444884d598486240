# Type stubs of the parvis module (python/src/*.cc; contract: docs/python.md). Images are numpy
# arrays: HxW uint8 grey or HxWx3 uint8 RGB unless said otherwise. python/tests/test_stubs.py
# checks that every public name of the extension is declared here with the same parameters.
from typing import Any, Callable, Iterable, Literal, Optional, Sequence, overload

import numpy as np
import numpy.typing as npt

__version__: str

Image = npt.NDArray[Any]
FloatImage = npt.NDArray[np.float32]
Color = Literal["rgb", "bgr"]

def simd_target() -> str: ...
def available_cpus() -> int: ...

class Executor:
    def __init__(self, threads: int = 0) -> None: ...
    @property
    def threads(self) -> int: ...
    @property
    def active_workers(self) -> int: ...
    @active_workers.setter
    def active_workers(self, n: int) -> None: ...

# ---- image files ----
def read_image(path: str, mode: Literal["any", "grey", "rgb"] = "any") -> Image: ...
def rgb_to_grey(image: Image, color: Color = "rgb") -> npt.NDArray[np.uint8]: ...
def write_png(path: str, image: Image) -> None: ...
def write_pnm(path: str, image: Image) -> None: ...
def write_pfm(path: str, image: npt.NDArray[np.float32]) -> None: ...

# ---- stereo ----
def stereo_cvf(left: Image, right: Image, *, num_disparities: int = 64, alpha: float = 0.9,
               tc: float = 0.028, tg: float = 0.008,
               color_mode: Literal["mean", "sum"] = "mean",
               border: Literal["truncated", "replicate"] = "truncated", radius: int = 9,
               eps: float = 0.0001, lr_check: bool = True, median_radius: int = 9,
               sigma_s: float = 9.0, sigma_c: float = 0.1, subpixel: bool = False,
               color: Color = "rgb", executor: Optional[Executor] = None,
               out: Optional[FloatImage] = None, return_stats: bool = False) -> Any:
    """FloatImage (`out` when given), or (FloatImage, dict) with return_stats=True."""

def stereo_ssd(left: Image, right: Image, *, num_disparities: int = 64, window: int = 9,
               multi_window: bool = False, lr_check: bool = False, fill: bool = True,
               color: Color = "rgb", executor: Optional[Executor] = None,
               out: Optional[FloatImage] = None, return_right: bool = False,
               return_stats: bool = False) -> Any:
    """FloatImage, or a tuple (disparity[, right_disparity][, stats])."""

# ---- features and geometry ----
def harris(image: Image, *, window: int = 3, k: float = 0.04, threshold: float = 0.0,
           relative_threshold: float = 0.01, nms_radius: int = 1, max_corners: int = 0,
           subpixel: bool = False, color: Color = "rgb", executor: Optional[Executor] = None,
           return_stats: bool = False) -> Any:
    """N x 3 float64 (x, y, response), or (corners, stats) with return_stats=True."""

def homography(pts1: npt.NDArray[np.floating[Any]], pts2: npt.NDArray[np.floating[Any]], *,
               threshold_px: float = 3.0, confidence: float = 0.995,
               stage_hypotheses: int = 192, max_stages: int = 100, seed: int = 0,
               min_inliers: int = 4, refine: bool = False,
               executor: Optional[Executor] = None
               ) -> tuple[Optional[npt.NDArray[np.float64]], npt.NDArray[np.bool_], dict[str, Any]]: ...

def register_images(image1: Image, image2: Image, *, max_features: int = 2000, levels: int = 8,
                    scale_factor: float = 1.2, ratio: float = 0.8, mutual: bool = False,
                    threshold_px: float = 3.0, confidence: float = 0.995,
                    stage_hypotheses: int = 192, max_stages: int = 100, seed: int = 0,
                    min_inliers: int = 8, refine: bool = False, alpha: float = 8.0,
                    beta: float = 0.3, check_geometry: bool = True, color: Color = "rgb",
                    executor: Optional[Executor] = None
                    ) -> tuple[Optional[npt.NDArray[np.float64]], npt.NDArray[np.bool_], dict[str, Any]]: ...

# ---- detection ----
class HogModel:
    @staticmethod
    def load(path: str) -> HogModel: ...
    @staticmethod
    def default_people() -> HogModel: ...
    @property
    def bias(self) -> float: ...
    @property
    def weights(self) -> npt.NDArray[np.float32]: ...

def hog_detect(image: Image, *, scale_step: float = 1.05, upscale: float = 1.0,
               hit_threshold: float = 0.0, max_levels: int = 64, group_threshold: int = 2,
               group_eps: float = 0.2, person_box: bool = True,
               schedule: Literal["bfdh", "scale-by-scale"] = "bfdh",
               model: Optional[HogModel] = None, color: Color = "rgb",
               executor: Optional[Executor] = None, return_stats: bool = False) -> Any:
    """(boxes N x 4 float64, scores N float64), plus a stats dict with return_stats=True."""

# ---- run-time manager ----
class Knobs:
    cores: int
    freq_khz: int
    def __init__(self, cores: int = 1, freq_khz: int = 0) -> None: ...

class KnobSpace:
    max_cores: int
    freq_khz: list[int]
    volt: list[float]
    core_capacity: list[float]
    def __init__(self, max_cores: int, freq_khz: list[int] = ..., volt: list[float] = ...,
                 core_capacity: list[float] = ...) -> None: ...

class Manager:
    def __init__(self, space: KnobSpace, **options: Any) -> None: ...
    def set_constraint(self, target_fps: float, power_cap_w: Optional[float] = None) -> None: ...
    def next_knobs(self) -> Knobs: ...
    def observe(self, knobs: Knobs, latency_ms: float, energy_j: Optional[float] = None,
                power_w: Optional[float] = None) -> None: ...
    @property
    def training(self) -> bool: ...
    @property
    def choice(self) -> Optional[dict[str, Any]]: ...
    @property
    def stats(self) -> dict[str, Any]: ...

class SimulatedPlatform:
    @staticmethod
    def builtin(name: str = "xeon-phi", seed: Optional[int] = None) -> SimulatedPlatform: ...
    @staticmethod
    def load(path: str, seed: Optional[int] = None) -> SimulatedPlatform: ...
    def space(self) -> KnobSpace: ...
    def run_frame(self, knobs: Knobs) -> dict[str, Any]: ...
    def true_point(self, knobs: Knobs) -> dict[str, float]:
        """The noise-free truth at `knobs` in the current state (the file's events up to now_s)."""
        ...
    @property
    def now_s(self) -> float: ...
    @property
    def frames(self) -> int: ...
    @property
    def name(self) -> str: ...

def builtin_platforms() -> list[str]: ...

class Scenario:
    def __init__(self, schedule: Sequence[tuple[float, float]], duration_s: float) -> None: ...
    @property
    def schedule(self) -> list[tuple[float, float]]: ...
    @property
    def duration_s(self) -> float: ...

def paper_fig9_scenario(seed: int, min_fps: float = 0.1, max_fps: float = 0.9,
                        total_s: float = 300.0) -> Scenario: ...
def run_scenario(workload: Any, scenario: Scenario, *, policy: str = "rtm",
                 headroom_percent: float = 0.0, power_cap_w: Optional[float] = None,
                 fixed: Optional[Knobs] = None, manager: dict[str, Any] = ...) -> dict[str, Any]: ...

# ---- the managed loop ----
class Kernel:
    @property
    def name(self) -> str: ...
    @property
    def stereo(self) -> bool: ...

class CvfKernel(Kernel):
    def __init__(self, **options: Any) -> None: ...
    def disparity(self) -> Optional[FloatImage]: ...

class SsdKernel(Kernel):
    def __init__(self, **options: Any) -> None: ...
    def disparity(self) -> Optional[FloatImage]: ...

class HarrisKernel(Kernel):
    def __init__(self, **options: Any) -> None: ...
    def corners(self) -> npt.NDArray[np.float64]: ...

class HogKernel(Kernel):
    def __init__(self, **options: Any) -> None: ...
    def detections(self) -> npt.NDArray[np.float64]: ...

class RegistrationKernel(Kernel):
    def __init__(self, **options: Any) -> None: ...
    def homography(self) -> Optional[npt.NDArray[np.float64]]: ...

class PythonKernel(Kernel):
    def __init__(self, fn: Callable[[Image, Optional[Image]], Any], stereo: bool = False) -> None: ...

class Loop:
    def __init__(self, kernel: Kernel, *, target_fps: Optional[float] = None, policy: str = "rtm",
                 threads: int = 0, headroom_percent: float = 0.0,
                 power_cap_w: Optional[float] = None, fixed: Optional[Knobs] = None,
                 overflow: Literal["wait", "drop-oldest"] = "wait", queue_frames: int = 1,
                 trace: str = "",
                 on_frame: Optional[Callable[[dict[str, Any], Kernel], Any]] = None,
                 sysfs_root: str = "/sys", frequency_knob: bool = True,
                 manager: dict[str, Any] = ...) -> None: ...
    def push(self, left: Image, right: Optional[Image] = None, *, index: Optional[int] = None,
             capture_ns: int = 0, dropped: int = 0,
             color: Color = "rgb") -> Optional[dict[str, Any]]: ...
    def finish(self) -> None: ...
    @property
    def summary(self) -> dict[str, Any]: ...
    @property
    def notes(self) -> list[str]: ...

def run_loop(kernel: Kernel, frames: Iterable[Any], *,
             on_frame: Optional[Callable[[dict[str, Any], Kernel], Any]] = None,
             color: Color = "rgb", **loop_options: Any) -> dict[str, Any]: ...
