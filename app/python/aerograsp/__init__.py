"""aerograsp: metric 3D feature models from stereo captures, and their detection.

Models (Model), calibrations and captures (StereoCalibration, read_capture), the online
detector (Detector) and the modeling pipeline (build), with numpy arrays in and out.
Options are dicts keyed with the command line's names, e.g. {"detect.match_ratio": 0.8}.
Errors: Error (a RuntimeError) for bad input, UsageError (an Error and a ValueError) for bad
options; a cancelled build raises KeyboardInterrupt.
"""
from ._aerograsp import (  # noqa: F401
    Capture,
    Detection,
    Detector,
    Error,
    Grasp,
    GraspDetection,
    Model,
    StereoCalibration,
    UsageError,
    __version__,
    build,
    read_capture,
)

__all__ = [
    "Capture",
    "Detection",
    "Detector",
    "Error",
    "Grasp",
    "GraspDetection",
    "Model",
    "StereoCalibration",
    "UsageError",
    "build",
    "read_capture",
]
