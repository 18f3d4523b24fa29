# Type stubs of the aerograsp Python module (the compiled aerograsp._aerograsp).
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Options = Mapping[str, Any]

class Error(RuntimeError):
    """A failed operation: bad input file, capture or model (the CLI's exit code 1)."""

class UsageError(Error, ValueError):
    """A bad option: unknown name, wrong type or out of range (the CLI's exit code 2)."""

class StereoCalibration:
    """A stereo rig: x_right = R x_left + T, T in metres. Read-only."""
    @staticmethod
    def read(path: str) -> StereoCalibration:
        """Reads an aerograsp calibration.yaml. Raises Error naming the file."""
    @property
    def left_size(self) -> Tuple[int, int]:
        """Left image size (width, height), px."""
    @property
    def right_size(self) -> Tuple[int, int]:
        """Right image size (width, height), px."""
    @property
    def left_K(self) -> npt.NDArray[np.float64]:
        """Left camera matrix (3x3)."""
    @property
    def right_K(self) -> npt.NDArray[np.float64]:
        """Right camera matrix (3x3)."""
    @property
    def left_distortion(self) -> list[float]:
        """Left distortion, OpenCV order k1 k2 p1 p2 [k3 [k4 k5 k6]] (may be empty)."""
    @property
    def right_distortion(self) -> list[float]:
        """Right distortion, OpenCV order (may be empty)."""
    @property
    def R(self) -> npt.NDArray[np.float64]:
        """Rotation right_from_left (3x3)."""
    @property
    def T(self) -> npt.NDArray[np.float64]:
        """Translation right_from_left, metres."""
    @property
    def baseline_m(self) -> float:
        """Baseline |T|, metres."""
    @property
    def source(self) -> str:
        """File(s) it was read from."""

class Grasp:
    """A parallel-gripper grasp in the object frame (z = approach, x = closing)."""
    name: str
    position_m: npt.NDArray[np.float64]
    approach: npt.NDArray[np.float64]
    closing: npt.NDArray[np.float64]
    opening_width_m: float
    approach_distance_m: float
    quality: float
    @property
    def object_from_grasp(self) -> npt.NDArray[np.float64]:
        """4x4 pose of the gripper frame in the object frame."""
    def to_dict(self) -> dict[str, Any]:
        """The grasp as a dict of its fields and object_from_grasp."""

class Model:
    """A metric feature model (.agm): points, descriptors, grasps."""
    name: str
    @staticmethod
    def read(path: str) -> Model:
        """Reads and validates a model file. Raises Error naming the file."""
    def write(self, path: str) -> None:
        """Validates the model and writes it atomically. Raises Error naming the file."""
    @property
    def points(self) -> npt.NDArray[np.float32]:
        """Points in the object frame, (N, 3) float32 metres (a read-only view)."""
    @property
    def colors(self) -> npt.NDArray[np.uint8]:
        """Point colours, (N, 3) uint8 RGB (a read-only view)."""
    @property
    def observation_counts(self) -> npt.NDArray[np.uint32]:
        """Observations per point, (N,) uint32."""
    @property
    def point_sigma_m(self) -> npt.NDArray[np.float32]:
        """Each point's largest position standard deviation, (N,) float32 metres (empty for
        models built before it was stored)."""
    @property
    def descriptors(self) -> np.ndarray:
        """(M, bytes) uint8 for binary descriptors, (M, n) float32 otherwise."""
    @property
    def descriptor_point(self) -> npt.NDArray[np.uint32]:
        """The point each descriptor row belongs to, (M,) uint32."""
    @property
    def feature_type(self) -> str:
        """DETECTOR+DESCRIPTOR, e.g. 'orb+orb'."""
    @property
    def bbox(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Bounding box in the object frame (min, max), metres."""
    @property
    def calibration(self) -> StereoCalibration:
        """The modeling capture's calibration."""
    @property
    def grasps(self) -> list[Grasp]:
        """The grasps (copies; edit with add_grasp / remove_grasp)."""
    @property
    def statistics(self) -> dict[str, Any]:
        """The build summary numbers (quality report under 'quality')."""
    @property
    def quality(self) -> Optional[dict[str, Any]]:
        """The build's quality report, or None."""
    @property
    def build_options(self) -> dict[str, Any]:
        """The options the model was built with (registry JSON)."""
    @property
    def views(self) -> list[dict[str, Any]]:
        """The modeling views (name, images, left_rect_from_object 4x4: the rectified left
        camera's pose, also under its older key cam_from_object, ...)."""
    @property
    def capture_path(self) -> str: ...
    @property
    def tool_version(self) -> str: ...
    @property
    def created_utc(self) -> str: ...
    def summary(self) -> dict[str, Any]:
        """The summary `aerograsp info` prints."""
    def add_grasp(
        self,
        name: str,
        position_m: Sequence[float],
        approach: Sequence[float],
        closing: Sequence[float] = ...,
        opening_width_m: float = 0.08,
        approach_distance_m: float = 0.1,
    ) -> Grasp:
        """Adds a grasp (as `aerograsp grasp add`) and returns it. Raises Error."""
    def remove_grasp(self, name: str) -> None:
        """Removes the grasp called name; raises Error listing the grasps."""
    def __len__(self) -> int: ...

class Capture:
    """An opened stereo capture (any layout the CLI reads)."""
    @property
    def calibration(self) -> StereoCalibration: ...
    @property
    def path(self) -> str: ...
    @property
    def format(self) -> str: ...
    @property
    def layout(self) -> str: ...
    @property
    def has_masks(self) -> bool: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def frame_names(self) -> list[str]: ...
    def __len__(self) -> int: ...
    def read(self, i: int) -> Tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
        """Frame i as (left, right): H x W grey or H x W x 3 BGR uint8."""
    def read_masks(
        self, i: int
    ) -> Tuple[Optional[npt.NDArray[np.uint8]], Optional[npt.NDArray[np.uint8]]]:
        """Frame i's masks (0 = ignore the pixel); None for an image without one."""

def read_capture(path: str, options: Optional[Options] = None) -> Capture:
    """Opens a capture folder or video. options: capture.* names."""

class GraspDetection:
    """A model grasp in a detected frame."""
    name: str
    camera_from_grasp: npt.NDArray[np.float64]
    arm_from_grasp: npt.NDArray[np.float64]
    @property
    def joints_deg(self) -> npt.NDArray[np.float64]: ...
    @property
    def reachable(self) -> bool: ...
    @property
    def reason(self) -> str: ...

class Detection:
    """The result of one model in one frame."""
    model: str
    found: bool
    camera_from_object: npt.NDArray[np.float64]
    left_rect_from_object: npt.NDArray[np.float64]
    rotation_std_deg: float
    translation_std_m: float
    inliers: int
    stereo_inliers: int
    ransac_inliers: int
    matches: int
    candidates: int
    stereo_features: int
    left_only: bool
    right_only: bool
    reprojection_error_px: float
    grasps: list[GraspDetection]
    @property
    def window(self) -> Tuple[int, int, int, int]: ...
    def to_dict(self, frame: str = "") -> dict[str, Any]:
        """The JSON line `aerograsp detect` writes."""

class Detector:
    """The online detector over one stereo stream (stateful: search windows)."""
    def __init__(
        self,
        models: Iterable[Union[Model, str]],
        calibration: StereoCalibration,
        options: Optional[Options] = None,
    ) -> None: ...
    def detect(self, left: np.ndarray, right: np.ndarray, name: str = "") -> list[Detection]:
        """One Detection per model, in model order. Releases the GIL."""
    def reset(self) -> None:
        """Forgets the search windows."""
    @property
    def last_frame_ms(self) -> float: ...
    @property
    def model_names(self) -> list[str]: ...

def build(
    capture_path: str,
    options: Optional[Options] = None,
    progress: Optional[Callable[[str, int, int], Any]] = None,
) -> Model:
    """Builds a model from a capture; Ctrl-C raises KeyboardInterrupt. Messages go to the
    logger 'aerograsp' (INFO)."""
