"""The horizon cut: the share of an image's height above the road that a detector never sees.

It is a property of a domain's camera, computed once per domain by :func:`write_crop` into
``crop.json`` (the workflow's rule ``crop``) and read by every stage that crops — detector
training and its validation, inference on a benchmark, label consistency; a checkpoint records
the cut it was trained with for ``hdlane detect``. The cut comes from the camera's flat-ground
horizon, a number the config gives, or a real benchmark's reference cut when its images come
without a camera."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import InputError
from ..core.io import read_json, write_json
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


def domain_crop(spec: float | str, kind: str, camera_path: str | Path | None, margin: float) -> dict[str, Any]:
    """A domain's cut and where it comes from (``given``, ``camera horizon`` or ``<kind> reference``),
    with the horizon row and image height it was computed from when a camera decided it."""
    if spec != "auto":
        return {"cut_top": cut_fraction(spec, kind, None, None, margin), "from": "given"}
    if not camera_path:
        return {"cut_top": cut_fraction(spec, kind, None, None, margin), "from": f"{kind} reference"}
    camera = Camera.load(camera_path)
    row = horizon_row(camera)
    return {"cut_top": cut_fraction(spec, kind, row, camera.height, margin), "from": "camera horizon",
            "horizon_row": round(row, 3), "image_height": int(camera.height), "horizon_margin": float(margin)}


def write_crop(out: str | Path, spec: float | str, kind: str, camera_path: str | Path | None,
               margin: float) -> dict[str, Any]:
    """Write a domain's ``crop.json`` (:func:`domain_crop`); returns what it wrote."""
    crop = domain_crop(spec, kind, camera_path, margin)
    write_json(out, crop)
    return crop


def read_crop(path: str | Path) -> float:
    """The cut of a ``crop.json``, checked: a number in [0, 0.9]."""
    crop = read_json(path)
    value = crop.get("cut_top") if isinstance(crop, dict) else None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 0.9:
        raise InputError(path, f"crop file needs 'cut_top', a share of the image height in [0, 0.9]; got {value!r}")
    return float(value)


def horizon_row(camera, distance_m: float = 1.0e5) -> float:
    """Image row of the flat-ground horizon straight ahead: a ground point ``distance_m`` ahead of
    the vehicle, projected with the camera's pose and distortion."""
    point = camera.vehicle_to_camera(np.array([[distance_m, 0.0, 0.0]]))
    return float(camera.project(point)[0, 1])
