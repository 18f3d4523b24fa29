"""Shared fixtures of the aerograsp Python tests: small captures rendered with `aerograsp synth`
and one model built from them through aerograsp.build (once per session)."""
import json
import logging
import os
import pathlib
import subprocess
import time

import numpy as np
import pytest

import aerograsp

SIZE = "640x360"


def pytest_configure(config):
    # Temporary folders go under TEST_TMPDIR when it is set (a private folder per test run).
    base = os.environ.get("TEST_TMPDIR")
    if base and not config.option.basetemp:
        os.makedirs(base, exist_ok=True)
        config.option.basetemp = os.path.join(base, "aerograsp_python_tests")


def aerograsp_bin():
    """The `aerograsp` program: $AEROGRASP_BIN, else bin/ beside the build tree's python/."""
    if os.environ.get("AEROGRASP_BIN"):
        return os.environ["AEROGRASP_BIN"]
    return str(pathlib.Path(aerograsp.__file__).resolve().parents[2] / "bin" / "aerograsp")


def synth(out, *args):
    subprocess.run([aerograsp_bin(), "-q", "synth", str(out), "--size", SIZE, *args], check=True)
    return out


@pytest.fixture(scope="session")
def orbit_capture(tmp_path_factory):
    """A rendered orbit of the box (the modeling capture)."""
    return synth(tmp_path_factory.mktemp("orbit") / "box", "--kind", "model", "--frames", "48")


@pytest.fixture(scope="session")
def approach_capture(tmp_path_factory):
    """A rendered approach towards the same box, with gt.json."""
    return synth(tmp_path_factory.mktemp("approach") / "box_approach", "--kind", "approach",
                 "--frames", "10", "--seed", "3")


@pytest.fixture(scope="session")
def build_run(orbit_capture):
    """The model built through aerograsp.build, the progress calls and log messages it made, and
    its seconds."""
    calls = []
    messages = []
    handler = logging.Handler()
    handler.emit = lambda record: messages.append(record.getMessage())
    logger = logging.getLogger("aerograsp")
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    start = time.monotonic()
    try:
        model = aerograsp.build(str(orbit_capture), {"build.name": "box"},
                                progress=lambda *call: calls.append(call))
    finally:
        logger.removeHandler(handler)
    return model, calls, time.monotonic() - start, messages


@pytest.fixture(scope="session")
def model(build_run):
    return build_run[0]


@pytest.fixture(scope="session")
def model_file(model, tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "box.agm"
    model.write(str(path))
    return path


def read_ground_truth(capture):
    """gt.json of a rendered capture: per frame name (T_left_from_object, in full view, object
    pixels), and the box's centre in the object frame."""
    gt = json.loads((pathlib.Path(capture) / "gt.json").read_text())
    height = gt["object"]["size_m"][2] if "size_m" in gt["object"] else gt["object"]["height_m"]
    frames = {f["name"]: (np.array(f["T_left_from_object"]),
                          f["object_present"] and not f["occluded"], f["object_pixels"])
              for f in gt["frames"]}
    return frames, np.array([0.0, 0.0, 0.5 * height, 1.0])


def pose_errors(found, truth, centre):
    """Centre error (mm) and rotation error (degrees) of a 4x4 pose against the truth, the
    rotation up to a half turn about the object's z axis as `detect --ground-truth` takes it
    (app/pose_error.h: a built model's x axis cannot tell the box from itself turned so)."""
    centre_mm = 1000 * np.linalg.norm((found @ centre)[:3] - (truth @ centre)[:3])
    r = truth[:3, :3].T @ found[:3, :3]
    angle = lambda m: np.degrees(np.arccos(np.clip((np.trace(m) - 1) / 2, -1, 1)))
    return centre_mm, min(angle(r), angle(np.diag([-1.0, -1.0, 1.0]) @ r))
