"""Pinhole camera with OpenCV's 5-coefficient lens distortion, and polyline clipping.

A calibration file (YAML or JSON) holds::

    image_width: 1920          # pixels
    image_height: 640
    fx: 1000.0                 # focal lengths and principal point, pixels
    fy: 1000.0
    cx: 960.0
    cy: 320.0
    distortion: [k1, k2, p1, p2, k3]   # OpenCV order; [] or omitted = none
    camera_to_vehicle:
      translation_m: [1.5, 0.0, 1.6]   # camera centre in the vehicle frame
      rotation_deg: {roll: 0.0, pitch: 2.0, yaw: 0.0}   # pitch > 0 looks down

Projection is world -> vehicle (pose) -> camera -> normalised -> distorted -> pixels; it is
vectorised over points and agrees with ``cv2.projectPoints`` to 1e-6 px.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..core.errors import InputError
from .geometry import OPTICAL_TO_VEHICLE, rpy_to_matrix

# The largest image side a calibration may give (a 65,536-px-wide sensor is beyond any camera; a
# larger number is a typo that would otherwise allocate masks of that size).
MAX_IMAGE_SIDE = 65536


def _shown(value: Any) -> str:
    """A value for a message: a 400-digit number is not read, its start is enough."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


@dataclass(frozen=True)
class Camera:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = ()
    translation: tuple[float, float, float] = (0.0, 0.0, 1.5)
    rotation_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # roll, pitch, yaw of the camera in the vehicle frame
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Any, source: str | Path = "<camera>") -> "Camera":
        if not isinstance(data, dict):
            raise InputError(source, "calibration must be a mapping of keys to values")
        required = ["image_width", "image_height", "fx", "fy", "cx", "cy", "camera_to_vehicle"]
        missing = [k for k in required if k not in data]
        if missing:
            raise InputError(source, f"calibration is missing key(s): {', '.join(missing)}")
        unknown = sorted(set(data) - set(required) - {"distortion"})
        if unknown:
            raise InputError(source, f"calibration has unknown key(s): {', '.join(unknown)}")

        def number(key: str, value: Any) -> float:
            # float() of an integer too large for a double overflows; YAML and JSON both allow one
            try:
                finite = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(float(value))
            except OverflowError:
                finite = False
            if not finite:
                raise InputError(source, f"'{key}' must be a finite number, got {_shown(value)}")
            return float(value)

        width, height = data["image_width"], data["image_height"]
        for key, value in (("image_width", width), ("image_height", height)):
            if isinstance(value, bool) or not isinstance(value, int) or not 0 < value <= MAX_IMAGE_SIDE:
                raise InputError(source, f"'{key}' must be a positive integer up to {MAX_IMAGE_SIDE}, got "
                                         f"{_shown(value)}")
        fx, fy = number("fx", data["fx"]), number("fy", data["fy"])
        cx, cy = number("cx", data["cx"]), number("cy", data["cy"])
        if fx <= 0 or fy <= 0:
            raise InputError(source, f"focal lengths must be positive, got fx={fx}, fy={fy}")
        if not (0 < cx < width and 0 < cy < height):
            raise InputError(source, f"principal point ({cx}, {cy}) lies outside the {width}x{height} image")
        dist = data.get("distortion") or []
        if not isinstance(dist, list) or len(dist) not in (0, 4, 5):
            raise InputError(source, "'distortion' must be a list of 4 or 5 numbers [k1, k2, p1, p2, (k3)]")
        dist = tuple(number("distortion", d) for d in dist)
        ext = data["camera_to_vehicle"]
        if not isinstance(ext, dict) or set(ext) != {"translation_m", "rotation_deg"}:
            raise InputError(source, "'camera_to_vehicle' needs exactly 'translation_m' and 'rotation_deg'")
        t = ext["translation_m"]
        if not isinstance(t, list) or len(t) != 3:
            raise InputError(source, "'camera_to_vehicle.translation_m' must be [x, y, z]")
        t = tuple(number("camera_to_vehicle.translation_m", v) for v in t)
        if t[2] <= 0:
            raise InputError(source, f"camera height {t[2]} m is not above the ground plane")
        rot = ext["rotation_deg"]
        if not isinstance(rot, dict) or set(rot) != {"roll", "pitch", "yaw"}:
            raise InputError(source, "'camera_to_vehicle.rotation_deg' needs exactly roll, pitch, yaw")
        rpy = tuple(number(f"camera_to_vehicle.rotation_deg.{k}", rot[k]) for k in ("roll", "pitch", "yaw"))
        if abs(rpy[1]) >= 80:
            raise InputError(source, f"camera pitch {rpy[1]} deg does not look at the road ahead")
        return cls(width, height, fx, fy, cx, cy, dist, t, rpy)

    @classmethod
    def load(cls, path: str | Path) -> "Camera":
        path = Path(path)
        if not path.is_file():
            raise InputError(path, "calibration file does not exist")
        from ..core.io import read_yaml

        data = read_yaml(path, "calibration", kind="YAML/JSON")
        return cls.from_dict(data, path)

    def to_dict(self) -> dict:
        roll, pitch, yaw = self.rotation_deg
        return {
            "image_width": self.width,
            "image_height": self.height,
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "distortion": list(self.distortion),
            "camera_to_vehicle": {
                "translation_m": list(self.translation),
                "rotation_deg": {"roll": roll, "pitch": pitch, "yaw": yaw},
            },
        }

    def save(self, path: str | Path) -> None:
        from ..core.io import write_text

        write_text(path, yaml.safe_dump(self.to_dict(), sort_keys=False))

    @classmethod
    def from_convention(cls, width: int, height: int, hfov_deg: float, height_m: float, pitch_deg: float,
                        forward_m: float = 1.5, k1: float = 0.0, principal_row: float = 0.5) -> "Camera":
        """A camera from the few numbers a road convention fixes (used by the synthetic world)."""
        fx = (width / 2.0) / np.tan(np.radians(hfov_deg) / 2.0)
        dist = (k1, 0.0, 0.0, 0.0, 0.0) if k1 else ()
        return cls(width, height, float(fx), float(fx), width / 2.0, height * principal_row, dist,
                   (forward_m, 0.0, height_m), (0.0, pitch_deg, 0.0))

    # --- frames -------------------------------------------------------------------------------
    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def rotation_camera_to_vehicle(self) -> np.ndarray:
        roll, pitch, yaw = np.radians(self.rotation_deg)
        return rpy_to_matrix(roll, pitch, yaw) @ OPTICAL_TO_VEHICLE

    def vehicle_to_camera(self, points_vehicle: np.ndarray) -> np.ndarray:
        r = self.rotation_camera_to_vehicle
        return (np.asarray(points_vehicle) - np.asarray(self.translation)) @ r

    def scaled(self, width: int, height: int) -> "Camera":
        """The same camera at another resolution (intrinsics scaled; distortion is in normalised units)."""
        sx, sy = width / self.width, height / self.height
        return Camera(width, height, self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy, self.distortion,
                      self.translation, self.rotation_deg)

    def pixel_rays_vehicle(self) -> np.ndarray:
        """(H, W, 3) unit-free ray directions of every pixel centre, in the vehicle frame (pinhole part;
        distortion is ignored, which only matters for effects such as lighting)."""
        key = ("rays",)
        if key not in self._cache:
            u, v = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
            d = np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones_like(u)], axis=-1)
            self._cache[key] = d @ self.rotation_camera_to_vehicle.T
        return self._cache[key]

    def world_to_camera_transform(self, pose_rotation: np.ndarray, pose_translation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R, t) with p_cam = R p_world + t for a vehicle pose (vehicle-to-world R, t)."""
        r_vc = self.rotation_camera_to_vehicle
        r = r_vc.T @ np.asarray(pose_rotation).T
        t = -r_vc.T @ (np.asarray(pose_rotation).T @ np.asarray(pose_translation) + np.asarray(self.translation))
        return r, t

    # --- projection ---------------------------------------------------------------------------
    def project(self, points_camera: np.ndarray) -> np.ndarray:
        """(n, 3) points in the optical frame (z > 0) to (n, 2) distorted pixel coordinates."""
        p = np.asarray(points_camera, dtype=np.float64)
        x = p[:, 0] / p[:, 2]
        y = p[:, 1] / p[:, 2]
        if self.distortion:
            k1, k2, p1, p2 = self.distortion[:4]
            k3 = self.distortion[4] if len(self.distortion) == 5 else 0.0
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
            yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        else:
            xd, yd = x, y
        return np.stack([self.fx * xd + self.cx, self.fy * yd + self.cy], axis=1)

    def clip_planes(self, near_m: float, far_m: float, margin: float = 0.25) -> np.ndarray:
        """Half-spaces (a, d) with a.p + d >= 0 bounding what can reach the image.

        Besides the near and far planes, four side planes bound the normalised coordinates
        to the undistorted image border widened by ``margin``; beyond it a distortion
        polynomial can fold points back into the image, so they are cut before projecting.
        """
        key = ("planes", near_m, far_m, margin)
        if key not in self._cache:
            xl, xr, yt, yb = self._normalised_bounds()
            wx, wy = (xr - xl) * margin, (yb - yt) * margin
            xl, xr, yt, yb = xl - wx, xr + wx, yt - wy, yb + wy
            self._cache[key] = np.array([
                [0.0, 0.0, 1.0, -near_m],
                [0.0, 0.0, -1.0, far_m],
                [1.0, 0.0, -xl, 0.0],
                [-1.0, 0.0, xr, 0.0],
                [0.0, 1.0, -yt, 0.0],
                [0.0, -1.0, yb, 0.0],
            ])
        return self._cache[key]

    def _normalised_bounds(self) -> tuple[float, float, float, float]:
        w, h = self.width, self.height
        border = np.concatenate([
            np.stack([np.linspace(0, w, 33), np.zeros(33)], 1),
            np.stack([np.linspace(0, w, 33), np.full(33, h)], 1),
            np.stack([np.zeros(33), np.linspace(0, h, 33)], 1),
            np.stack([np.full(33, w), np.linspace(0, h, 33)], 1),
        ])
        if self.distortion:
            import cv2

            norm = cv2.undistortPoints(border.reshape(-1, 1, 2), self.K, np.array(self.distortion)).reshape(-1, 2)
        else:
            norm = np.stack([(border[:, 0] - self.cx) / self.fx, (border[:, 1] - self.cy) / self.fy], 1)
        return float(norm[:, 0].min()), float(norm[:, 0].max()), float(norm[:, 1].min()), float(norm[:, 1].max())


def clip_polygon(points: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """Clip a closed (n, 3) polygon (no repeated last vertex) to the half-spaces ``a.p + d >= 0``
    (Sutherland-Hodgman). Returns the clipped polygon, with fewer than 3 vertices when nothing is left."""
    poly = np.asarray(points, dtype=np.float64)
    for plane in planes:
        if len(poly) < 3:
            break
        f = poly @ plane[:3] + plane[3]
        inside = f >= 0
        if inside.all():
            continue
        if not inside.any():
            return poly[:0]
        nxt = np.roll(np.arange(len(poly)), -1)
        cross = inside != inside[nxt]
        t = np.where(cross, f / np.where(cross, f - f[nxt], 1.0), 0.0)
        hits = poly + t[:, None] * (poly[nxt] - poly)
        # Vertex i (if inside) then the crossing on edge i -> i+1 (if any), in order.
        keys = np.concatenate([2 * np.nonzero(inside)[0], 2 * np.nonzero(cross)[0] + 1])
        pts = np.concatenate([poly[inside], hits[cross]])
        poly = pts[np.argsort(keys, kind="stable")]
    return poly


def clip_polyline(points: np.ndarray, planes: np.ndarray) -> list[np.ndarray]:
    """Clip an (n, 3) polyline to the intersection of half-spaces ``a.p + d >= 0``.

    A segment crossing a plane is cut at the crossing, so the result is a list of pieces
    (each with >= 2 vertices) that lie entirely inside; a line that leaves and re-enters
    gives several pieces.
    """
    pieces = [np.asarray(points, dtype=np.float64)]
    for plane in planes:
        a, d = plane[:3], plane[3]
        out: list[np.ndarray] = []
        for piece in pieces:
            f = piece @ a + d
            inside = f >= 0
            if inside.all():
                out.append(piece)
                continue
            if not inside.any():
                continue
            # Inside vertices and crossing points, in order along the line (vertex i has key 2i,
            # the crossing on segment i has key 2i+1); a run ends at each crossing that leaves.
            cross = np.nonzero(inside[:-1] != inside[1:])[0]
            t = f[cross] / (f[cross] - f[cross + 1])
            hits = piece[cross] + t[:, None] * (piece[cross + 1] - piece[cross])
            keep = np.nonzero(inside)[0]
            keys = np.concatenate([2 * keep, 2 * cross + 1])
            points = np.concatenate([piece[keep], hits])
            order = np.argsort(keys, kind="stable")
            keys, points = keys[order], points[order]
            leaving = 2 * cross[inside[cross]] + 1
            ends = np.searchsorted(keys, leaving) + 1
            out.extend(run for run in np.split(points, ends) if len(run))
        pieces = [p for p in out if len(p) >= 2 and np.linalg.norm(p[-1] - p[0]) > 0]
    return pieces
