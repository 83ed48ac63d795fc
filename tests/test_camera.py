import cv2
import numpy as np
import pytest

from hdlane.world.camera import Camera, clip_polyline
from hdlane.core.errors import InputError
from hdlane.world.geometry import matrix_to_quat, quat_to_matrix, rpy_to_matrix


def _camera(dist=()):
    return Camera(1640, 590, 1100.0, 1090.0, 820.5, 300.25, dist, (1.5, 0.1, 1.55), (0.4, 3.0, -1.2))


@pytest.mark.parametrize("dist", [(), (-0.28, 0.09, 0.001, -0.0015, -0.012), (0.05, -0.01, 0.0, 0.0)])
def test_projection_matches_opencv(dist):
    cam = _camera(dist)
    rng = np.random.default_rng(0)
    pose_r = rpy_to_matrix(0.01, -0.02, 0.7)
    pose_t = np.array([120.0, -40.0, 3.0])
    # Points ahead of the camera within the image's field of view.
    local = np.stack([rng.uniform(5, 60, 500), rng.uniform(-10, 10, 500), rng.uniform(-2, 1, 500)], 1)
    world = local @ pose_r.T + pose_t
    r, t = cam.world_to_camera_transform(pose_r, pose_t)
    cam_pts = world @ r.T + t
    assert (cam_pts[:, 2] > 0).all()
    ours = cam.project(cam_pts)
    rvec, _ = cv2.Rodrigues(r)
    ref, _ = cv2.projectPoints(world.reshape(-1, 1, 3), rvec, t, cam.K, np.array(dist, float) if dist else None)
    np.testing.assert_allclose(ours, ref.reshape(-1, 2), atol=1e-6, rtol=0)
    # The vehicle path (pose then camera extrinsics) gives the same camera coordinates.
    via_vehicle = cam.vehicle_to_camera((world - pose_t) @ pose_r)
    np.testing.assert_allclose(via_vehicle, cam_pts, atol=1e-9)


def test_camera_looking_ahead_maps_forward_to_principal_point():
    cam = Camera.from_convention(1000, 500, 90.0, 1.5, 0.0)
    uv = cam.project(cam.vehicle_to_camera(np.array([[50.0, 0.0, 1.5]])))
    np.testing.assert_allclose(uv, [[500.0, 250.0]], atol=1e-9)
    # A point to the left of the vehicle appears left in the image; the ground appears below.
    left, ground = cam.project(cam.vehicle_to_camera(np.array([[20.0, 3.0, 1.5], [20.0, 0.0, 0.0]])))
    assert left[0] < 500 and ground[1] > 250


def test_clip_line_crossing_near_plane():
    planes = np.array([[0.0, 0.0, 1.0, -1.0]])  # z >= 1
    line = np.array([[0.0, 0.0, -3.0], [2.0, 1.0, 5.0], [4.0, 0.0, 9.0]])
    pieces = clip_polyline(line, planes)
    assert len(pieces) == 1
    first = pieces[0][0]
    assert first[2] == pytest.approx(1.0)
    # The crossing lies on the original segment: z from -3 to 5 reaches 1 at t = 0.5.
    np.testing.assert_allclose(first, [1.0, 0.5, 1.0])
    np.testing.assert_allclose(pieces[0][1:], line[1:])


def test_clip_line_leaving_and_reentering_gives_two_pieces():
    planes = np.array([[0.0, 0.0, 1.0, -1.0]])
    line = np.array([[0, 0, 5.0], [0, 0, -5.0], [1, 0, 5.0]])
    pieces = clip_polyline(line, planes)
    assert len(pieces) == 2
    assert all((p[:, 2] >= 1 - 1e-12).all() for p in pieces)
    assert clip_polyline(np.array([[0, 0, -1.0], [0, 1, -2.0]]), planes) == []


def test_clip_planes_keep_everything_that_projects_into_the_image():
    cam = _camera((-0.28, 0.09, 0.0, 0.0, 0.0))
    planes = cam.clip_planes(1.0, 100.0)
    rng = np.random.default_rng(1)
    pts = np.stack([rng.uniform(-40, 40, 4000), rng.uniform(-20, 20, 4000), rng.uniform(1.5, 90, 4000)], 1)
    uv = cam.project(pts)
    in_image = (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
    inside = (pts @ planes[:, :3].T + planes[:, 3] >= 0).all(axis=1)
    assert in_image.sum() > 100
    assert inside[in_image].all()


def test_quaternion_round_trip():
    r = rpy_to_matrix(np.array([0.1, -0.5, 3.0]), np.array([0.2, 0.3, -1.2]), np.array([2.5, -3.0, 0.0]))
    np.testing.assert_allclose(quat_to_matrix(matrix_to_quat(r)), r, atol=1e-12)


@pytest.mark.parametrize("change, message", [
    ({"fx": -10.0}, "focal lengths must be positive"),
    ({"cx": 5000.0}, "principal point"),
    ({"image_width": 0}, "image_width"),
    ({"camera_to_vehicle": {"translation_m": [0, 0, -1.0], "rotation_deg": {"roll": 0, "pitch": 0, "yaw": 0}}},
     "not above the ground"),
    ({"fy": float("nan")}, "finite number"),
    ({"distortion": [0.1, 0.2]}, "distortion"),
    ({"focal": 3}, "unknown key"),
])
def test_impossible_calibration_is_rejected_naming_the_file(tmp_path, change, message):
    data = _camera().to_dict()
    data.update(change)
    path = tmp_path / "calib.yaml"
    import yaml

    path.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError, match=message) as info:
        Camera.load(path)
    assert str(path) in str(info.value)


def test_calibration_round_trip(tmp_path):
    cam = _camera((-0.2, 0.05, 0.0, 0.0, 0.0))
    cam.save(tmp_path / "c.yaml")
    assert Camera.load(tmp_path / "c.yaml") == cam
