"""Model: arrays, grasps, write/read round trip, errors naming the file."""
import numpy as np
import pytest

import aerograsp


def test_model_arrays(model):
    n = len(model)
    assert n > 300
    assert model.points.shape == (n, 3) and model.points.dtype == np.float32
    assert model.colors.shape == (n, 3) and model.colors.dtype == np.uint8
    assert model.descriptors.dtype == np.uint8  # ORB, binary.
    assert model.descriptors.shape[0] == model.descriptor_point.shape[0] >= n
    assert model.descriptors.shape[1] == 32
    assert model.descriptor_point.max() < n
    assert model.feature_type == "orb+orb"
    assert model.name == "box"
    assert not model.points.flags.writeable  # A view of the model, not a copy.
    # Each point's position standard deviation: a fraction of a millimetre to a few.
    assert model.point_sigma_m.shape == (n,) and model.point_sigma_m.dtype == np.float32
    assert 0.0002 < np.median(model.point_sigma_m) < 0.003
    assert model.quality["point_sigma_mm"]["median"] == pytest.approx(
        1000 * np.median(model.point_sigma_m), rel=0.05)
    # The rendered box is 160 x 100 x 70 mm.
    lo, hi = model.bbox
    assert np.allclose(1000 * (hi - lo), [160, 100, 70], atol=15), 1000 * (hi - lo)
    assert isinstance(model.statistics, dict) and "quality" in model.statistics
    assert model.quality == model.statistics["quality"]
    assert model.summary()["points"] == n
    assert model.calibration.baseline_m > 0
    assert len(model.views) > 0 and model.views[0]["left_rect_from_object"].shape == (4, 4)
    # The older key is kept as an alias.
    assert (model.views[0]["cam_from_object"] == model.views[0]["left_rect_from_object"]).all()


def test_grasps_and_round_trip(model, tmp_path):
    path = tmp_path / "edited.agm"
    before = [g.name for g in model.grasps]
    model.write(str(path))
    edited = aerograsp.Model.read(str(path))
    g = edited.add_grasp("top", position_m=[0, 0, 0.07], approach=[0, 0, -1], closing=[1, 0, 0],
                         opening_width_m=0.12)
    assert g.name == "top" and g.object_from_grasp.shape == (4, 4)
    assert np.allclose(g.object_from_grasp[:3, 3], [0, 0, 0.07])
    with pytest.raises(aerograsp.Error, match="top"):
        edited.add_grasp("top", position_m=[0, 0, 0.07], approach=[0, 0, -1])
    edited.write(str(path))

    again = aerograsp.Model.read(str(path))
    assert np.array_equal(again.points, model.points)
    assert np.array_equal(again.colors, model.colors)
    assert np.array_equal(again.descriptors, model.descriptors)
    assert [x.name for x in again.grasps] == before + ["top"]
    top = again.grasps[-1]
    assert np.allclose(top.object_from_grasp, g.object_from_grasp)
    assert top.opening_width_m == pytest.approx(0.12)
    assert top.to_dict()["name"] == "top"

    again.remove_grasp("top")
    assert [x.name for x in again.grasps] == before
    with pytest.raises(aerograsp.Error, match="nope"):
        again.remove_grasp("nope")


def test_missing_model_names_the_file(model, tmp_path):
    missing = str(tmp_path / "no_such_model.agm")
    with pytest.raises(aerograsp.Error, match="no_such_model.agm") as info:
        aerograsp.Model.read(missing)
    assert isinstance(info.value, RuntimeError)
    assert not isinstance(info.value, aerograsp.UsageError)
    with pytest.raises(aerograsp.Error, match="no_such_model.agm"):
        aerograsp.Detector([missing], model.calibration)
    garbage = tmp_path / "garbage.agm"
    garbage.write_bytes(b"not a model at all")
    with pytest.raises(aerograsp.Error, match="garbage.agm"):
        aerograsp.Model.read(str(garbage))
