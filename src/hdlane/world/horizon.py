"""The horizon cut: the share of an image's height above the road that a detector never sees,
owned here for every stage that crops (training sets, inference, label consistency, ``hdlane
detect``): from a camera's flat-ground horizon, a number the config gives, or a real benchmark's
reference cut when its images come without a camera."""

from __future__ import annotations

import numpy as np

from .camera import Camera

# Reference cut heights of the real benchmarks (rows removed from the top / image height), used
# for a dataset root that comes without a camera: CULane 240 of 590 (SCNN / ERFNet), TuSimple 160
# of 720 (its first h_sample).
REFERENCE_CUT = {"culane": 240 / 590, "tusimple": 160 / 720, "source": 0.0}


def cut_fraction(spec: float | str, kind: str, horizon_row: float | None, image_height: int | None,
                 margin: float) -> float:
    """The share of the image height cut from the top before the detector sees it.

    ``spec`` a number: taken as given. ``auto`` with a camera: its flat-ground horizon row minus
    ``margin`` x height (hills and camera pitch put lanes a little above the flat horizon).
    ``auto`` without a camera (a real dataset root): the benchmark's reference cut."""
    if spec != "auto":
        value = float(spec)
    elif horizon_row is None or image_height is None:
        value = REFERENCE_CUT[kind]
    else:
        value = horizon_row / image_height - margin
    return float(min(max(value, 0.0), 0.9))


def camera_cut(spec: float | str, kind: str, camera_path: str | None, margin: float) -> float:
    """:func:`cut_fraction` from a camera file (or none)."""
    if spec != "auto" or not camera_path:
        return cut_fraction(spec, kind, None, None, margin)
    camera = Camera.load(camera_path)
    return cut_fraction(spec, kind, horizon_row(camera), camera.height, margin)


def horizon_row(camera, distance_m: float = 1.0e5) -> float:
    """Image row of the flat-ground horizon straight ahead: a ground point ``distance_m`` ahead of
    the vehicle, projected with the camera's pose and distortion."""
    point = camera.vehicle_to_camera(np.array([[distance_m, 0.0, 0.0]]))
    return float(camera.project(point)[0, 1])
