"""CameraModel: geometry round trips and YAML validation with file:line:col."""

import numpy as np
import pytest

from stargazer.errors import UserError
from stargazer.sensing import CameraModel


def test_project_backproject_round_trip_with_distortion():
    cam = CameraModel.looking_at([0.2, 0.3, 0.6], [1.7, 0.0, 0.3], (640, 480), 75)
    cam = CameraModel(cam.K, [0.08, -0.12, 0.001, -0.002, 0.02], cam.size, cam.T_base_camera)
    rng = np.random.default_rng(1)
    P = np.array([1.75, 0.0, 0.3]) + rng.uniform(-0.3, 0.3, (50, 3))
    uv = cam.project(P)
    assert ((uv > 0) & (uv < [640, 480])).all()
    z = cam.to_camera(P)[:, 2]
    back = cam.to_base(cam.backproject(uv, z))
    assert np.abs(back - P).max() < 1e-4
    rays = cam.rays(uv)
    d = (P - cam.position) / np.linalg.norm(P - cam.position, axis=1, keepdims=True)
    assert np.abs(rays - d).max() < 1e-5


def test_camera_axes_are_opencv():
    cam = CameraModel.looking_at([0.0, 0.0, 0.5], [2.0, 0.0, 0.5])
    # optical axis (+z camera) = base +x; image right (+x camera) = base -y; image down = base -z
    assert np.allclose(cam.R[:, 2], [1, 0, 0]) and np.allclose(cam.R[:, 0], [0, -1, 0])
    assert np.allclose(cam.R[:, 1], [0, 0, -1])
    u, v = cam.project([[2.0, -0.1, 0.6]])[0]
    assert u > 320 and v < 240


def test_dict_and_yaml_round_trip(tmp_path):
    cam = CameraModel.default()
    assert CameraModel.from_dict(cam.to_dict()) == cam
    f = tmp_path / "cam.yaml"
    cam.save(f)
    assert CameraModel.load(f) == cam
    g = tmp_path / "cal.yaml"
    g.write_text("sensing_camera:\n" + "".join("  " + line + "\n" for line in f.read_text().splitlines()))
    assert CameraModel.load(g, key="sensing_camera") == cam
    assert cam.scaled((1280, 960)).K[0, 0] == pytest.approx(2 * cam.K[0, 0])


def test_malformed_yaml_gives_located_errors(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("K: [[500, 0, 320], [0, 500, 240], [0, 0, 1]]\nsize: [640, 48.5]\n"
                 "T_base_camera: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]]\ndistortion: [0, 0]\n")
    with pytest.raises(UserError) as err:
        CameraModel.load(f)
    msg = str(err.value)
    assert f"{f}:4:1: unknown camera model key 'distortion'" in msg
    with pytest.raises(UserError) as err:
        CameraModel.load(tmp_path / "missing.yaml")
    assert "cannot read file" in str(err.value)
    f.write_text("K: [[500, 0, 320], [0, 500, 240], [0, 0, 1]]\nsize: [640, 48.5]\n"
                 "T_base_camera: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]]\n")
    with pytest.raises(UserError) as err:
        CameraModel.load(f)
    lines = str(err.value).splitlines()
    assert lines[0].startswith(f"{f}:2:7: 'size'") and lines[1].startswith(f"{f}:3:16: 'T_base_camera' must be a rigid")


def test_reads_the_file_stargazer_calibrate_writes(tmp_path):
    from stargazer.sensing.calibration import load_camera_model, save_calibration

    cam = CameraModel.looking_at([0.1, 0.2, 0.5], [1.75, 0.0, 0.4], (1280, 720), 65)
    cam = CameraModel(cam.K, [0.1, -0.2, 0.001, 0.0, 0.05], cam.size, cam.T_base_camera)
    f = tmp_path / "calib.yaml"
    save_calibration(f, cam.K, cam.dist, cam.size, cam.T_base_camera)
    loaded = load_camera_model(f)
    assert isinstance(loaded, CameraModel) and loaded == cam
    assert CameraModel.load(f, key="camera") == cam
    with pytest.raises(UserError, match="no 'sensing' camera model"):
        CameraModel.load(f, key="sensing")
