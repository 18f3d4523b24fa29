"""Options dicts go through the CLI's OptionRegistry: bad ones raise UsageError naming them."""
import pytest

import aerograsp


def test_usage_error_is_an_error_and_a_value_error():
    assert issubclass(aerograsp.UsageError, aerograsp.Error)
    assert issubclass(aerograsp.UsageError, ValueError)
    assert issubclass(aerograsp.Error, RuntimeError)


def test_detector_options(model):
    cal = model.calibration
    with pytest.raises(aerograsp.UsageError, match="detect.no_such_option"):
        aerograsp.Detector([model], cal, {"detect.no_such_option": 1})
    with pytest.raises(aerograsp.UsageError, match="detect.match_ratio"):
        aerograsp.Detector([model], cal, {"detect.match_ratio": -2.0})
    with pytest.raises(aerograsp.UsageError, match="detect.min_inliers"):
        aerograsp.Detector([model], cal, {"detect.min_inliers": 2.5})
    with pytest.raises(aerograsp.UsageError, match="detect.matcher"):
        aerograsp.Detector([model], cal, {"detect.matcher": "psychic"})
    # Flat and nested names, as in a --config file.
    aerograsp.Detector([model], cal, {"detect.match_ratio": 0.8, "arm": {"link1_m": 0.25}})


def test_capture_and_build_options(orbit_capture):
    with pytest.raises(aerograsp.UsageError, match="capture.calib_unit"):
        aerograsp.read_capture(str(orbit_capture), {"capture.calib_unit": "far"})
    with pytest.raises(aerograsp.UsageError, match="features.max_features"):
        aerograsp.build(str(orbit_capture), {"features.max_features": 3})
    with pytest.raises(aerograsp.UsageError, match="detect.match_ratio"):
        aerograsp.build(str(orbit_capture), {"detect.match_ratio": 0.8})  # Not a build option.


def test_bad_capture_names_it(tmp_path):
    with pytest.raises(aerograsp.Error, match="no_such_capture"):
        aerograsp.read_capture(str(tmp_path / "no_such_capture"))
    with pytest.raises(aerograsp.Error, match="no_such_capture"):
        aerograsp.build(str(tmp_path / "no_such_capture"))
