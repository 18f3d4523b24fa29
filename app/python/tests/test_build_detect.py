"""build() with a progress callback and cancellation; Detector on a rendered approach, poses
against the renderer's ground truth."""
import os
import signal
import threading

import numpy as np
import pytest

import aerograsp
from conftest import pose_errors, read_ground_truth


def test_build_reports_progress(build_run):
    model, calls, _, messages = build_run
    stages = [stage for stage, _, _ in calls]
    assert "features" in stages and "bundle adjustment" in stages, sorted(set(stages))
    assert all(done <= total for _, done, total in calls if total > 0)
    assert any(m.startswith("scene: ") for m in messages), messages  # Logged as `aerograsp`.


def test_build_cancel_from_progress(orbit_capture):
    class Stop(Exception):
        pass

    def stop(stage, done, total):
        if done >= 1:
            raise Stop(stage)
    with pytest.raises(Stop):  # The callable's own exception cancels the build.
        aerograsp.build(str(orbit_capture), progress=stop)


def test_build_ctrl_c(orbit_capture, build_run):
    # SIGINT while the build runs without the GIL cancels it through its Progress: it stops
    # before its last stage, and build() raises KeyboardInterrupt.
    stages = []
    timer = threading.Timer(0.2 * build_run[2], os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            aerograsp.build(str(orbit_capture), progress=lambda stage, d, t: stages.append(stage))
    finally:
        timer.cancel()
    assert stages and "model" not in stages, sorted(set(stages))
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # Python's again.


def test_build_releases_the_gil(orbit_capture):
    # Python code keeps running while a build runs in another thread.
    result = {}
    build = lambda: result.update(model=aerograsp.build(str(orbit_capture)))
    worker = threading.Thread(target=build)
    worker.start()
    spins = 0
    while worker.is_alive():
        spins += 1
    worker.join()
    # Millions of spins in the seconds it takes; tens of thousands only if the GIL were held.
    assert len(result["model"]) > 300 and spins > 200000, spins


def test_capture(approach_capture):
    capture = aerograsp.read_capture(str(approach_capture))
    assert len(capture) == 10 and capture.frame_names[0] == "000000.png"
    left, right = capture.read(0)
    assert left.dtype == np.uint8 and left.shape[:2] == (360, 640) and right.shape == left.shape
    cal = capture.calibration
    assert cal.left_size == (640, 360) and cal.left_K.shape == (3, 3) and cal.R.shape == (3, 3)
    assert cal.baseline_m == pytest.approx(np.linalg.norm(cal.T))
    assert capture.layout == "folders" and not capture.has_masks
    assert capture.read_masks(-1) == (None, None)
    with pytest.raises(IndexError):
        capture.read(10)


def test_detect_against_ground_truth(model, approach_capture):
    capture = aerograsp.read_capture(str(approach_capture))
    truth, centre = read_ground_truth(approach_capture)
    detector = aerograsp.Detector([model], capture.calibration)
    clear = found = 0
    errors = []
    for i, name in enumerate(capture.frame_names):
        left, right = capture.read(i)
        (d,) = detector.detect(left, right, name)
        assert d.model == "box"
        T, in_view, pixels = truth[name]
        # Clearly visible: unoccluded and at least 3500 object pixels (the far end of the approach,
        # 1 m away at 640x360, shows the box in about 2500 pixels and is found in some frames).
        if not in_view or pixels < 3500:
            continue
        clear += 1
        if not d.found:
            continue
        found += 1
        assert d.camera_from_object.shape == (4, 4)
        assert d.rotation_std_deg > 0 and d.translation_std_m > 0 and d.inliers >= 8
        assert d.to_dict(name)["found"]
        errors.append(pose_errors(d.camera_from_object, T, centre))
    print("found %d of %d clear frames; centre mm, rotation deg:" % (found, clear), errors)
    assert clear >= 6 and found == clear
    assert max(e[0] for e in errors) < 10
    assert max(e[1] for e in errors) < 2


def test_detect_grey_grasps_and_reset(model_file, approach_capture):
    capture = aerograsp.read_capture(str(approach_capture))
    left, right = capture.read(5)
    with_grasp = aerograsp.Model.read(str(model_file))
    grasp = with_grasp.add_grasp("top", position_m=[0, 0, 0.07], approach=[0, 0, -1])
    detector = aerograsp.Detector([with_grasp], capture.calibration, {"detect.match_ratio": 0.9})
    to_grey = lambda im: im if im.ndim == 2 else im.mean(axis=2).astype(np.uint8)
    (d,) = detector.detect(to_grey(left), to_grey(right))
    detector.reset()
    (again,) = detector.detect(left, right)
    assert d.found and again.found
    (g,) = again.grasps
    assert g.name == "top"
    assert np.allclose(g.camera_from_grasp, again.camera_from_object @ grasp.object_from_grasp)
    assert g.arm_from_grasp.shape == (4, 4) and g.joints_deg.shape == (3,)
    assert isinstance(g.reachable, bool) and (g.reachable or g.reason)
    line = again.to_dict("000005.png")
    assert line["grasps"][0]["name"] == "top" and len(line["grasps"][0]["joints_deg"]) == 3
    with pytest.raises(ValueError):
        detector.detect(left.astype(np.float32), right)
    with pytest.raises(aerograsp.Error):  # Not the calibration's image size.
        detector.detect(left[:100], right[:100])
