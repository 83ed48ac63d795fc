"""A procedural photo renderer: HD-map tile + pose + camera -> a road scene (OpenCV + NumPy).

Painter's algorithm with frustum clipping; polygons are filled with OpenCV's anti-aliased
rasterizer (and ``supersample`` > 1 renders larger and area-downsamples, for small outputs). Layers, far to near within each:

1. sky (gradient + clouds) and off-road ground (grass, dirt or concrete texture);
2. asphalt from the map's ``road_surface`` outlines, with grain, blotches, wear and patches;
3. lane markings from the map with their real pattern (dash length/gap/phase along the feature, so
   dashes stay put between frames), double lines, colour and wear; optional road arrows, and at a
   crossroad a crossing road with zebra crossing and stop line instead of lane markings;
4. roadside objects placed once per map along its road edges (buildings with windows, trees,
   street lamps, barriers) and other vehicles on the lanes ahead (they occlude markings);
5. lighting: day / overcast / dusk / night, cast shadows, headlight cone and street-lamp pools at
   night, lamp, head- and tail-light glow, sun or headlight glare (dazzle);
6. camera: exposure, sensor noise, blur, vignetting.

Every style parameter is drawn (:mod:`.style`) per frame from a configurable distribution — or, for
a source drive of sessions, once per session and jittered per frame — and returned as a flat
record, so each photo says how it was made.
"""

from __future__ import annotations

import zlib
from typing import Any

import cv2
import numpy as np
from scipy.spatial import cKDTree

from ..core.errors import InputError
from ..maps.markings import dash_intervals, dash_pattern, line_kinds
from ..maps.tiles import MapFeatures
from ..world.camera import Camera, clip_polygon
from ..world.geometry import polyline_lengths, resample_polyline, vertex_runs
from .style import Style

WHITE = np.array([232.0, 234.0, 236.0])  # BGR
YELLOW = np.array([40.0, 175.0, 225.0])
SHIFT = 4  # sub-pixel bits for cv2 polygon filling
LANE_CLEARANCE_M = 2.0  # from a lane centre line sampled every 2 m: half a 3.5 m lane plus a margin


def _hash01(*keys: int) -> float:
    return (zlib.crc32(np.asarray(keys, dtype=np.int64).tobytes()) & 0xFFFFFFFF) / 2 ** 32


def _ribbon(line: np.ndarray, left: float, right: float) -> np.ndarray:
    """Closed ground polygon covering lateral offsets [right, left] (metres, + = left) of a polyline."""
    d = np.gradient(line[:, :2], axis=0)
    n = np.stack([-d[:, 1], d[:, 0]], 1)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)
    n3 = np.concatenate([n, np.zeros((len(n), 1))], 1)
    return np.concatenate([line + left * n3, (line + right * n3)[::-1]])


def painted_pieces(coords: np.ndarray, record: dict[str, Any], s0: np.ndarray) -> list[np.ndarray]:
    """Ground polygons of a marking's paint (dashes, double lines) for a run of its vertices.

    ``s0`` is the arc length of each vertex from the feature's start, so dash positions follow
    ``dash_phase_m`` along the whole feature and do not move between frames (the rules are
    :mod:`hdlane.maps.markings`', shared with the masks stage's attribute map).
    """
    kinds = line_kinds(record["pattern"])
    if not kinds or len(coords) < 2:
        return []
    w = float(record["width_m"] or 0.15)
    sep = 0.5 * w + 0.06  # half distance between the two lines of a double marking
    lines = [(0.0, kinds[0])] if len(kinds) == 1 else [(sep, kinds[0]), (-sep, kinds[1])]
    dash, gap, phase = dash_pattern(record)
    out = []
    for offset, kind in lines:
        if kind == "solid":
            out.append(_ribbon(coords, offset + w / 2, offset - w / 2))
            continue
        for a, b in dash_intervals(s0[0], s0[-1], dash, gap, phase):
            ss = np.concatenate([[a], s0[(s0 > a) & (s0 < b)], [b]])
            piece = np.stack([np.interp(ss, s0, coords[:, j]) for j in range(3)], 1)
            out.append(_ribbon(piece, offset + w / 2, offset - w / 2))
    return out


class SceneRenderer:
    """Renders photos of one map with one camera; reuse it for many frames."""

    def __init__(self, features: MapFeatures, camera: Camera, width: int, height: int, supersample: int = 1,
                 seed: int = 0, max_range_m: float = 120.0):
        if supersample < 1:
            raise InputError("render.supersample", f"must be >= 1, got {supersample}")
        self.out_size = (width, height)
        self.ss = supersample
        self.camera = camera.scaled(width * supersample, height * supersample)
        self.max_range = max_range_m
        self._canvas, self._object_light, self._object_light_value = None, None, None  # see _cover
        self._occluders, self._drawing_vehicle = None, False
        self.occluders: np.ndarray | None = None  # the last frame's vehicle pixels (see render)
        self.planes = self.camera.clip_planes(0.5, max_range_m, margin=0.3)
        self.seed = seed
        self._index_features(features)
        self._place_roadside(features)
        rays = self.camera.pixel_rays_vehicle()
        cz = self.camera.translation[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(rays[..., 2] < -1e-6, -cz / rays[..., 2], np.inf)
        self.ground_forward = t * rays[..., 0]  # metres ahead where each pixel's ray meets flat ground
        self.ground_lateral = t * rays[..., 1]
        rng = np.random.default_rng([seed, 77])
        h, w = self.camera.height, self.camera.width
        self.grain = cv2.GaussianBlur(rng.normal(0, 1, (h * 2, w * 2)).astype(np.float32), (0, 0), 0.7 * supersample)
        small = rng.normal(0, 1, (h // 8 + 8, w // 8 + 8)).astype(np.float32)
        self.blotch = cv2.resize(small, (w * 2, h * 2), interpolation=cv2.INTER_CUBIC)
        self.ground = np.isfinite(self.ground_forward) & (self.ground_forward > 0)
        self.sky = ~self.ground | (self.ground_forward > 4 * max_range_m)
        self.horizon = float(np.clip(np.argmax(self.ground, axis=0).mean(), 1, h - 1))
        self.sky_v = np.clip(np.arange(h, dtype=np.float32) / self.horizon, 0, 1)[:, None, None]
        self.haze = np.clip(np.nan_to_num(self.ground_forward, posinf=1e9) / 150.0, 0, 1).astype(np.float32)[..., None]
        yy, xx = np.mgrid[0:height, 0:width]
        self.vignette = (1.0 - 0.35 * ((xx / width - 0.5) ** 2 + (yy / height - 0.5) ** 2)).astype(np.float32)[..., None]

    # --- map geometry ------------------------------------------------------------------------
    def _index_features(self, features: MapFeatures) -> None:
        self.marks, self.surfaces, self.centres, self.edges = [], [], [], []
        for record, coords in zip(features.records, features.coords):
            if record["layer"] == "marking" and record["pattern"] != "none" and record["kind"] != "virtual":
                dense = resample_polyline(coords, 1.0)
                self.marks.append((record, dense, polyline_lengths(dense)))
            elif record["layer"] == "road_surface":
                self.surfaces.append(coords[:-1] if np.allclose(coords[0], coords[-1]) else coords)
            elif record["layer"] == "lane_centerline":
                self.centres.append(resample_polyline(coords, 2.0))
            elif record["layer"] == "road_edge":
                self.edges.append(resample_polyline(coords, 2.0))

        def tree(items, key):
            if not items:
                return None, np.zeros(0, int)
            pts = np.concatenate([key(it) for it in items])
            owner = np.concatenate([np.full(len(key(it)), i) for i, it in enumerate(items)])
            return cKDTree(pts[:, :2]), owner

        self.mark_tree, self.mark_owner = tree(self.marks, lambda m: m[1])
        self.surface_tree, self.surface_owner = tree(self.surfaces, lambda s: s)
        self.centre_points = np.concatenate(self.centres) if self.centres else np.zeros((0, 3))
        self.centre_tree = cKDTree(self.centre_points[:, :2]) if len(self.centre_points) else None
        self.centre_tangent = np.concatenate([np.gradient(c, axis=0) for c in self.centres]) if self.centres else \
            np.zeros((0, 3))

    def _place_roadside(self, features: MapFeatures) -> None:
        """Objects along road edges, placed once from the map (same objects in every frame)."""
        objs = []
        for e, edge in enumerate(self.edges):
            d = np.gradient(edge[:, :2], axis=0)
            n = np.stack([-d[:, 1], d[:, 0]], 1)
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)
            for i in range(0, len(edge), 4):  # every ~8 m
                u = _hash01(self.seed, e, i)
                p = edge[i]
                if self.centre_tree is not None:
                    da = self.centre_tree.query(p[:2] + 3 * n[i])[0]
                    db = self.centre_tree.query(p[:2] - 3 * n[i])[0]
                    out = n[i] if da > db else -n[i]
                else:
                    out = n[i]
                kind_u = _hash01(self.seed, e, i, 1)
                kind = "building" if kind_u < 0.3 else "tree" if kind_u < 0.7 else "lamp" if kind_u < 0.85 else "barrier"
                r1, r2, r3 = (_hash01(self.seed, e, i, k) for k in (2, 3, 4))
                heading = np.arctan2(d[i, 1], d[i, 0])
                if kind == "building":
                    size = (8 + 12 * r1, 6 + 8 * r2, 5 + 25 * r3 ** 2)
                    centre = p[:2] + out * (4 + 6 * r2 + size[1] / 2)
                elif kind == "tree":
                    size = (0.3, 0.3, 2 + 2 * r1)
                    centre = p[:2] + out * (1.5 + 3 * r2)
                elif kind == "lamp":
                    size = (0.2, 0.2, 7 + 3 * r1)
                    centre = p[:2] + out * 0.8
                else:
                    size = (8.0, 0.3, 0.8)
                    centre = p[:2] + out * 0.5
                if kind == "lamp" or kind == "tree":
                    footprint = (0.0, 0.0)
                else:
                    footprint = size[:2]
                if self._on_a_lane(centre, heading, *footprint):
                    continue  # an edge of one road can face another road's lanes (junctions, real maps)
                colour = r1 * 1000 % 1.0
                objs.append((kind, centre[0], centre[1], p[2], heading, *size, u, colour, r3, out[0], out[1]))
        dtype = [("kind", "U8"), ("x", float), ("y", float), ("z", float), ("heading", float), ("length", float),
                 ("width", float), ("height", float), ("keep", float), ("colour", float), ("r", float),
                 ("ox", float), ("oy", float)]
        self.objects = np.array(objs, dtype=dtype) if objs else np.zeros(0, dtype=dtype)
        self.object_tree = cKDTree(np.stack([self.objects["x"], self.objects["y"]], 1)) if len(objs) else None

    def _on_a_lane(self, centre: np.ndarray, heading: float, length: float, width: float) -> bool:
        """Whether an object's footprint (length along ``heading`` x width, about ``centre``) comes
        within LANE_CLEARANCE_M of any lane centre line, i.e. would stand on a lane."""
        if self.centre_tree is None:
            return False
        a = np.linspace(-0.5, 0.5, max(int(np.ceil(length / 2.0)), 1) + 1) * length
        b = np.linspace(-0.5, 0.5, max(int(np.ceil(width / 2.0)), 1) + 1) * width
        along, across = np.array([np.cos(heading), np.sin(heading)]), np.array([-np.sin(heading), np.cos(heading)])
        grid = centre[None, None, :] + a[:, None, None] * along + b[None, :, None] * across
        return bool(self.centre_tree.query(grid.reshape(-1, 2))[0].min() < LANE_CLEARANCE_M)

    # --- primitives --------------------------------------------------------------------------
    def _to_camera(self, pts: np.ndarray) -> np.ndarray:
        return pts @ self.R.T + self.t

    def _project_polygon(self, poly: np.ndarray, camera_frame: bool = False) -> tuple[np.ndarray, float] | None:
        cam = poly if camera_frame else self._to_camera(poly)
        clipped = clip_polygon(cam, self.planes)
        if len(clipped) < 3:
            return None
        return self.camera.project(clipped), float(clipped[:, 2].mean())

    def _fill(self, img: np.ndarray, poly: np.ndarray, colour, camera_frame: bool = False) -> float | None:
        """Clip, project and fill (anti-aliased) a planar polygon; returns its mean depth or None."""
        found = self._project_polygon(poly, camera_frame)
        if found is None:
            return None
        uv, depth = found
        pts = [np.round(uv * (1 << SHIFT)).astype(np.int32)]
        cv2.fillPoly(img, pts, colour, lineType=cv2.LINE_AA, shift=SHIFT)
        self._cover(img, lambda target, value: cv2.fillPoly(target, pts, value, lineType=cv2.LINE_8, shift=SHIFT))
        return depth

    def _cover(self, img: np.ndarray, draw) -> None:
        """While an object is drawn on the canvas, ``draw(target, value)`` also writes its light into
        the object-light map, so the object is lit as a whole: by the light where it stands, not
        by the per-pixel light of the ground or the sky behind it (which put a hard edge at the
        horizon across every building and tree at night, dusk and overcast)."""
        if self._object_light_value is not None and img is self._canvas:
            draw(self._object_light, float(self._object_light_value))
            # Vehicles claim their pixels in the occluder mask; a nearer roadside object gives them back.
            draw(self._occluders, 1.0 if self._drawing_vehicle else 0.0)

    def _alpha(self, poly: np.ndarray) -> tuple[int, int, np.ndarray] | None:
        """Anti-aliased coverage (0..1) of a polygon on a crop around it: (x0, y0, alpha)."""
        found = self._project_polygon(poly)
        if found is None:
            return None
        uv = found[0]
        h, w = self.camera.height, self.camera.width
        x0, y0 = np.clip(np.floor(uv.min(0)).astype(int) - 1, 0, [w - 1, h - 1])
        x1, y1 = np.clip(np.ceil(uv.max(0)).astype(int) + 2, 0, [w, h])
        if x1 <= x0 or y1 <= y0:
            return None
        crop = np.zeros((y1 - y0, x1 - x0), np.uint8)
        pts = np.round((uv - [x0, y0]) * (1 << SHIFT)).astype(np.int32)
        cv2.fillPoly(crop, [pts], 255, lineType=cv2.LINE_AA, shift=SHIFT)
        return int(x0), int(y0), crop.astype(np.float32)[..., None] / 255.0

    def _paint(self, img: np.ndarray, poly: np.ndarray, colour: np.ndarray, opacity: float = 1.0) -> bool:
        """Blend a colour into ``img`` over a polygon with anti-aliased edges."""
        found = self._alpha(poly)
        if found is None:
            return False
        x0, y0, a = found
        region = img[y0:y0 + a.shape[0], x0:x0 + a.shape[1]]
        a = a * opacity
        region[:] = (region * (1 - a) + np.asarray(colour, np.float32) * a).astype(img.dtype)
        return True

    def _scale_region(self, img: np.ndarray, poly: np.ndarray, factor: float) -> None:
        found = self._alpha(poly)
        if found is not None:
            x0, y0, a = found
            region = img[y0:y0 + a.shape[0], x0:x0 + a.shape[1]]
            region[:] = np.clip(region * (1 - a + a * factor), 0, 255).astype(img.dtype)

    def _vehicle_to_world(self, pts: np.ndarray) -> np.ndarray:
        return pts @ self.pose_R.T + self.pose_t

    # --- the frame ---------------------------------------------------------------------------
    def render(self, rotation: np.ndarray, translation: np.ndarray, style: Style) -> np.ndarray:
        """The frame's photo (BGR uint8). Its occluder mask — the pixels where another vehicle hides
        the road, 1 there and 0 elsewhere (uint8, at the photo's size) — is left in ``occluders``."""
        rng = np.random.default_rng(style.seed)
        self.pose_R, self.pose_t = np.asarray(rotation), np.asarray(translation)
        self.R, self.t = self.camera.world_to_camera_transform(self.pose_R, self.pose_t)
        h, w = self.camera.height, self.camera.width
        img = self._sky_and_ground(style, rng)  # uint8 canvas: OpenCV anti-aliases fills on it
        light_layer = np.zeros((h, w, 3), np.uint8)  # emissive, added after lighting
        self._canvas = img
        self._object_light = np.full((h, w), -1.0, np.float32)  # light of the object covering a pixel; -1: none
        self._occluders = np.zeros((h, w), np.float32)
        self._road(img, style, rng)
        if style.crossroad:
            self._crossroad(img, style, rng)
        else:
            self._markings(img, style)
            for _ in range(style.arrows):
                self._arrow(img, style, rng)
        shadow = self._shadows(style, rng)
        self._objects_and_vehicles(img, light_layer, style, rng)

        # Lighting: ground lit by sun (minus shadows) or headlights/lamps; the sky keeps its colour.
        # Ground far enough to be haze fades into the sky's light over 2-4x the range (the sky mask
        # starts at 4x: a step there was a line under the horizon), and every roadside object or
        # vehicle takes the light where it stands.
        sky_factor = self._sky_factor(style)
        factor = self._light_map(style) * (1.0 - shadow)
        far = np.clip((np.nan_to_num(self.ground_forward, posinf=4 * self.max_range) - 2 * self.max_range)
                      / (2 * self.max_range), 0, 1).astype(np.float32)
        factor = factor * (1 - far) + sky_factor * far
        factor[self.sky] = sky_factor
        covered = self._object_light >= 0
        factor[covered] = self._object_light[covered]
        self._canvas = None
        occluders = self._occluders
        if self.ss > 1:
            occluders = cv2.resize(occluders, self.out_size, interpolation=cv2.INTER_AREA)
        self.occluders = (occluders >= 0.5).astype(np.uint8)
        out = img.astype(np.float32) * factor[..., None]
        glow = light_layer.astype(np.float32)
        if style.glare > 0:
            glow = self._glare(glow, style, rng)
        small = cv2.resize(glow, (max(w // 8, 1), max(h // 8, 1)), interpolation=cv2.INTER_AREA)
        bloom = cv2.resize(cv2.GaussianBlur(small, (0, 0), 1.5), (w, h), interpolation=cv2.INTER_LINEAR)
        out += glow + bloom * 2.0
        out *= style.exposure
        if self.ss > 1:
            out = cv2.resize(out, self.out_size, interpolation=cv2.INTER_AREA)
        if style.blur > 0:
            out = cv2.GaussianBlur(out, (0, 0), style.blur)
        out *= self.vignette
        out += rng.normal(0, style.noise, out.shape).astype(np.float32)
        return np.clip(out, 0, 255).astype(np.uint8)

    def _sky_factor(self, style: Style) -> float:
        return {"day": 1.0, "overcast": 0.95, "dusk": 0.8, "night": 1.0}[style.lighting]

    def _sky_and_ground(self, style: Style, rng: np.random.Generator) -> np.ndarray:
        h, w = self.camera.height, self.camera.width
        tops = {"day": (200, 140, 70), "overcast": (175, 170, 165), "dusk": (120, 70, 90), "night": (35, 18, 10)}
        bottoms = {"day": (245, 215, 180), "overcast": (210, 208, 205), "dusk": (90, 140, 230), "night": (60, 40, 30)}
        top = np.array(tops[style.lighting], np.float32) * (1 + 0.08 * style.sky_hue)
        bottom = np.array(bottoms[style.lighting], np.float32)
        img = np.broadcast_to(top * (1 - self.sky_v) + bottom * self.sky_v, (h, w, 3)).copy()
        if style.lighting in ("day", "overcast"):
            clouds = cv2.resize(rng.random((6, 12)).astype(np.float32), (w, h), interpolation=cv2.INTER_CUBIC)
            img += (np.clip(clouds - 0.55, 0, 1) * 120)[..., None] * (1 - self.sky_v)
        ground_colour = np.array({"grass": (60, 110, 85), "dirt": (80, 105, 125),
                                  "concrete": (135, 138, 140)}[style.ground], np.float32)
        oy, ox = int(rng.integers(0, h)), int(rng.integers(0, w))
        tex = 1 + 0.2 * self.blotch[oy:oy + h, ox:ox + w] + 0.08 * self.grain[oy:oy + h, ox:ox + w]
        gcol = ground_colour * tex[..., None] * (1 - self.haze) + bottom * 0.8 * self.haze
        img = np.where(self.ground[..., None], gcol, img)
        return np.clip(img, 0, 255).astype(np.uint8)

    def _nearby(self, tree, owner, radius: float) -> np.ndarray:
        if tree is None:
            return np.zeros(0, int)
        idx = tree.query_ball_point(self.pose_t[:2], radius)
        return np.unique(owner[idx]) if len(idx) else np.zeros(0, int)

    def _road(self, img: np.ndarray, style: Style, rng: np.random.Generator) -> None:
        h, w = img.shape[:2]
        road = np.zeros((h, w), np.uint8)
        for i in self._nearby(self.surface_tree, self.surface_owner, self.max_range + 30):
            self._fill(road, self.surfaces[i], 255)
        oy, ox = int(rng.integers(0, h)), int(rng.integers(0, w))
        base = style.asphalt * (1 + 0.06 * self.grain[oy:oy + h, ox:ox + w] + 0.05 * self.blotch[oy:oy + h, ox:ox + w])
        tint = np.array([1 + style.asphalt_tint / 100, 1.0, 1 - style.asphalt_tint / 100], np.float32)
        asphalt = base[..., None] * tint * (1 - 0.5 * self.haze) + img * 0.5 * self.haze
        a = road.astype(np.float32)[..., None] / 255.0
        img[:] = np.clip(img * (1 - a) + asphalt * a, 0, 255).astype(np.uint8)
        # Patches and wear: darker or lighter quads lying on the road ahead (vehicle frame).
        for _ in range(int(rng.integers(0, 4))):
            x0, y0 = rng.uniform(5, 50), rng.uniform(-6, 6)
            L, W, ang = rng.uniform(1, 6), rng.uniform(0.5, 3), rng.uniform(-0.5, 0.5)
            quad = np.array([[0, 0, 0], [L, 0, 0], [L, W, 0], [0, W, 0]], float)
            c, s_ = np.cos(ang), np.sin(ang)
            quad = quad @ np.array([[c, s_, 0], [-s_, c, 0], [0, 0, 1]]) + [x0, y0, 0]
            self._scale_region(img, self._vehicle_to_world(quad), rng.uniform(0.75, 1.2))

    def _markings(self, img: np.ndarray, style: Style) -> None:
        starts = np.concatenate([[0], np.cumsum([len(m[1]) for m in self.marks])])
        polys = []
        for run in vertex_runs(self.mark_tree, self.mark_owner, self.pose_t[:2], self.max_range + 10):
            if len(run) < 2:
                continue
            m = int(self.mark_owner[run[0]])
            record, dense, s0 = self.marks[m]
            local = run - starts[m]
            fade = float(np.clip(style.marking_fade + 0.25 * (_hash01(self.seed, m) - 0.5), 0, 1))
            colour = YELLOW if record["color"] == "yellow" else WHITE
            for piece in painted_pieces(dense[local], record, s0[local]):
                polys.append((piece, colour, fade))
        for piece, colour, fade in polys:
            self._paint(img, piece, colour, 1 - fade)

    def _arrow(self, img: np.ndarray, style: Style, rng: np.random.Generator) -> None:
        if self.centre_tree is None:
            return
        d = rng.uniform(8, 30)
        ahead = self._vehicle_to_world(np.array([[d, 0.0, 0.0]]))[0]
        _, j = self.centre_tree.query(ahead[:2])
        centre, tangent = self.centre_points[j], self.centre_tangent[j]
        fwd = tangent / max(np.linalg.norm(tangent), 1e-9)
        left = np.array([-fwd[1], fwd[0], 0.0])
        shape = np.array([[0, -0.15], [3.0, -0.15], [3.0, -0.6], [4.6, 0.0], [3.0, 0.6], [3.0, 0.15], [0, 0.15]])
        poly = centre + shape[:, :1] * fwd + shape[:, 1:] * left
        self._paint(img, poly, WHITE, 1 - float(np.clip(style.marking_fade, 0, 1)))

    def _crossroad(self, img: np.ndarray, style: Style, rng: np.random.Generator) -> None:
        """A junction ahead: a crossing road, a stop line and a zebra crossing; no lane lines."""
        d, width = rng.uniform(6, 14), rng.uniform(10, 22)
        band = np.array([[d, -60, 0], [d + width, -60, 0], [d + width, 60, 0], [d, 60, 0]], float)
        self._paint(img, self._vehicle_to_world(band), np.full(3, style.asphalt * 0.95, np.float32))
        opacity = 1 - style.marking_fade
        for k in np.arange(-8.0, 8.0, 1.0):
            stripe = np.array([[d - 4, k, 0], [d - 1, k, 0], [d - 1, k + 0.5, 0], [d - 4, k + 0.5, 0]])
            self._paint(img, self._vehicle_to_world(stripe), WHITE, opacity)
        stop = np.array([[d - 5.5, -8, 0], [d - 5.1, -8, 0], [d - 5.1, 0.5, 0], [d - 5.5, 0.5, 0]])
        self._paint(img, self._vehicle_to_world(stop), WHITE, opacity)

    def _shadows(self, style: Style, rng: np.random.Generator) -> np.ndarray:
        h, w = self.camera.height, self.camera.width
        shadow = np.zeros((h, w), np.float32)
        for _ in range(style.n_shadows):
            x0 = rng.uniform(3, 45)
            side = rng.choice([-1.0, 1.0])
            y_edge, reach = side * rng.uniform(5, 12), rng.uniform(3, 14)
            L = rng.uniform(2, 14)
            quad = np.array([[x0, y_edge, 0], [x0 + L, y_edge, 0], [x0 + L + rng.uniform(-3, 3), y_edge - side * reach, 0],
                             [x0 + rng.uniform(-3, 3), y_edge - side * reach, 0]])
            found = self._alpha(self._vehicle_to_world(quad))
            if found is not None:
                x0, y0, a = found
                region = shadow[y0:y0 + a.shape[0], x0:x0 + a.shape[1]]
                np.maximum(region, a[..., 0], out=region)
        if style.n_shadows:
            shadow = cv2.GaussianBlur(shadow, (0, 0), 1.5 * self.ss) * style.shadow_strength
        return shadow

    def _light_map(self, style: Style) -> np.ndarray:
        return self._light_at(self.ground_forward, self.ground_lateral, self.ground, style)

    def _light_at(self, fwd, lat, ground, style: Style) -> np.ndarray:
        """Light falling on the ground at (forward, lateral) metres from the vehicle: the sun, or
        at night ambient + the headlight cone + street-lamp pools (``ground``: where the point is
        on the ground at all)."""
        fwd, lat, ground = np.asarray(fwd, float), np.asarray(lat, float), np.asarray(ground, bool)
        if style.lighting != "night":
            return np.full(ground.shape, style.sun, np.float32)
        with np.errstate(invalid="ignore"):
            cone = np.clip(1.2 - np.abs(lat) / (0.35 * np.maximum(fwd, 0.1) + 1.5), 0, 1)
            beam = np.where(ground, 1.6 * cone * np.exp(-np.maximum(fwd, 0) / 28.0), 0)
        light = style.ambient + beam
        # Street-lamp pools: lamps near the road within range light the ground below them.
        for v in self._lamps_ahead():
            dist2 = (fwd - v[0]) ** 2 + (lat - v[1]) ** 2
            light = light + np.where(ground, 1.2 * np.exp(-dist2 / 60.0), 0)
        return light.astype(np.float32)

    def _lamps_ahead(self) -> list[np.ndarray]:
        """Vehicle-frame positions of the street lamps within 90 m that are not behind the camera."""
        if self.object_tree is None:
            return []
        out = []
        for k in self.object_tree.query_ball_point(self.pose_t[:2], 90):
            o = self.objects[k]
            if o["kind"] == "lamp":
                v = (np.array([o["x"], o["y"], o["z"]]) - self.pose_t) @ self.pose_R
                if v[0] >= 0:
                    out.append(v)
        return out

    def _objects_and_vehicles(self, img: np.ndarray, light_layer: np.ndarray, style: Style,
                              rng: np.random.Generator) -> None:
        items = []  # (depth, draw callable)
        if self.object_tree is not None:
            for k in self.object_tree.query_ball_point(self.pose_t[:2], self.max_range):
                o = self.objects[k]
                if o["keep"] > style.roadside_density and o["kind"] != "lamp":
                    continue
                v = (np.array([o["x"], o["y"], o["z"]]) - self.pose_t) @ self.pose_R
                if v[0] < 1.0:
                    continue
                items.append((v[0], ("object", o)))
        for vehicle in self._place_vehicles(style, rng):
            items.append((vehicle[0][0], ("vehicle", vehicle)))
        night = style.lighting == "night"
        for _, (kind, item) in sorted(items, key=lambda it: -it[0]):
            base = np.array([item["x"], item["y"], item["z"]]) if kind == "object" else item[1]
            v = (base - self.pose_t) @ self.pose_R
            self._object_light_value = float(self._light_at(v[0], v[1], True, style))
            if kind == "object":
                self._draw_object(img, light_layer, item, night)
            else:
                self._drawing_vehicle = True
                self._draw_vehicle(img, light_layer, item, night)
                self._drawing_vehicle = False
        self._object_light_value = None

    def _box_faces(self, centre: np.ndarray, heading: float, size: tuple[float, float, float], z0: float = 0.0):
        L, W, H = size
        c, s = np.cos(heading), np.sin(heading)
        local = np.array([[x, y, z] for z in (0, H) for x, y in ((-L / 2, -W / 2), (L / 2, -W / 2), (L / 2, W / 2), (-L / 2, W / 2))])
        pts = local @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + [centre[0], centre[1], centre[2] + z0]
        faces = [(0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7), (4, 5, 6, 7)]
        out = []
        for f in faces:  # outward normals from the corner order
            q = pts[list(f)]
            out.append((q, np.cross(q[1] - q[0], q[3] - q[0])))
        return out

    def _draw_box(self, img, centre, heading, size, colour, z0=0.0) -> list[tuple[np.ndarray, np.ndarray]]:
        drawn = []
        sun = np.array([0.4, -0.5, 0.77])
        eye = self.pose_t + self.pose_R @ np.asarray(self.camera.translation)
        for quad, nrm in self._box_faces(centre, heading, size, z0):
            n = nrm / max(np.linalg.norm(nrm), 1e-9)
            if np.dot(quad.mean(0) - eye, n) >= 0:
                continue  # faces away from the camera
            shade = 0.55 + 0.45 * max(np.dot(n, sun), 0)
            if self._fill(img, quad, tuple(float(c) * shade for c in colour)) is not None:
                drawn.append((quad, n))
        return drawn

    def _draw_object(self, img, light_layer, o, night: bool) -> None:
        centre = np.array([o["x"], o["y"], o["z"]])
        kind = o["kind"]
        if kind == "building":
            palette = [(150, 160, 170), (110, 120, 140), (180, 185, 190), (90, 100, 120), (140, 150, 120)]
            colour = palette[int(o["colour"] * len(palette)) % len(palette)]
            faces = self._draw_box(img, centre, o["heading"], (o["length"], o["width"], o["height"]), colour)
            for quad, n in faces[:2]:
                if abs(n[2]) > 0.5:
                    continue
                self._windows(img, light_layer, quad, night)
        elif kind == "tree":
            self._draw_box(img, centre, o["heading"], (0.35, 0.35, o["height"]), (40, 60, 80))
            top = self._to_camera(np.array([centre + [0, 0, o["height"] + 1.2]]))[0]
            if top[2] > 1.0:
                uv = self.camera.project(top[None])[0]
                radius = self.camera.fx * (1.5 + 1.5 * o["r"]) / top[2]
                green = (40 + 30 * o["colour"], 95 + 40 * o["r"], 50)
                centre_px, r16 = tuple(np.round(uv * 16).astype(int)), int(radius * 16)
                cv2.circle(img, centre_px, r16, green, -1, cv2.LINE_8, 4)
                self._cover(img, lambda target, value: cv2.circle(target, centre_px, r16, value, -1, cv2.LINE_8, 4))
        elif kind == "lamp":
            self._draw_box(img, centre, o["heading"], (0.18, 0.18, o["height"]), (120, 125, 130))
            head = centre + [0, 0, o["height"]] - np.array([o["ox"], o["oy"], 0]) * 1.2
            cam = self._to_camera(head[None])[0]
            if cam[2] > 1.0:
                uv = self.camera.project(cam[None])[0]
                r = max(self.camera.fx * 0.25 / cam[2], 1.0)
                cv2.circle(img, tuple(np.round(uv).astype(int)), int(r), (200, 220, 230), -1)
                if night:
                    cv2.circle(light_layer, tuple(np.round(uv).astype(int)), int(r * 1.5), (120, 200, 255), -1)
        else:
            self._draw_box(img, centre, o["heading"], (o["length"], o["width"], o["height"]), (175, 180, 185))

    def _windows(self, img, light_layer, quad, night: bool) -> None:
        a, b, c, d = quad  # bottom-left, bottom-right, top-right, top-left
        width, height = np.linalg.norm(b - a), np.linalg.norm(d - a)
        if width < 3 or height < 4 or self._to_camera(quad.mean(0)[None])[0, 2] > 70:
            return
        cols, rows = int(width // 3.0), int(height // 3.2)
        for i in range(cols):
            for j in range(rows):
                u0, u1 = (i + 0.25) / cols, (i + 0.75) / cols
                v0, v1 = (j + 0.3) / rows, (j + 0.8) / rows
                corners = [a + (b - a) * u + (d - a) * v for u, v in ((u0, v0), (u1, v0), (u1, v1), (u0, v1))]
                lit = night and _hash01(self.seed, i, j, int(a[0])) < 0.35
                self._fill(light_layer if lit else img, np.array(corners), (60, 140, 200) if lit else (70, 60, 55))

    def _place_vehicles(self, style: Style, rng: np.random.Generator) -> list:
        if self.centre_tree is None or style.n_vehicles == 0:
            return []
        idx = self.centre_tree.query_ball_point(self.pose_t[:2], 75)
        if not idx:
            return []
        idx = np.array(idx)
        local = (self.centre_points[idx] - self.pose_t) @ self.pose_R
        ok = (local[:, 0] > 11) & (local[:, 0] < 75) & (np.abs(local[:, 1]) < 12)
        idx, local = idx[ok], local[ok]
        placed = []
        for _ in range(style.n_vehicles * 3):
            if len(placed) >= style.n_vehicles or len(idx) == 0:
                break
            k = int(rng.integers(len(idx)))
            if any(np.linalg.norm(local[k, :2] - p[0][:2]) < 7 for p in placed):
                continue
            tangent = self.centre_tangent[idx[k]]
            heading = np.arctan2(tangent[1], tangent[0])
            vehicle_heading = np.arctan2(self.pose_R[1, 0], self.pose_R[0, 0])
            oncoming = np.cos(heading - vehicle_heading) < 0
            kind = rng.choice(["car", "car", "car", "van", "truck"])
            size = {"car": (4.4, 1.8, 1.45), "van": (5.0, 2.0, 2.1), "truck": (8.0, 2.5, 3.2)}[kind]
            colour = tuple(float(c) for c in rng.choice([[30, 30, 30], [200, 200, 205], [40, 40, 160], [150, 90, 40],
                                                        [120, 120, 125], [230, 230, 230], [30, 90, 40]]))
            placed.append((local[k], self.centre_points[idx[k]], heading, size, colour, oncoming, kind))
        return placed

    def _draw_vehicle(self, img, light_layer, vehicle, night: bool) -> None:
        _, centre, heading, (L, W, H), colour, oncoming, kind = vehicle
        fwd = np.array([np.cos(heading), np.sin(heading), 0.0])
        left = np.array([-fwd[1], fwd[0], 0.0])
        shadow = centre + np.array([[-L / 2 - 0.3, -W / 2 - 0.2], [L / 2 + 0.3, -W / 2 - 0.2], [L / 2 + 0.3, W / 2 + 0.2],
                                    [-L / 2 - 0.3, W / 2 + 0.2]]) @ np.stack([fwd, left])
        self._scale_region(img, shadow, 0.35)
        body_h = H * (0.55 if kind == "car" else 0.8)
        self._draw_box(img, centre, heading, (L, W, body_h), colour, z0=0.3)
        cabin = (L * 0.55, W * 0.9, H - body_h - 0.3) if kind == "car" else (L * 0.25, W, H - body_h - 0.3)
        cabin_centre = centre - fwd * (0.1 * L if kind == "car" else -0.35 * L)
        if cabin[2] > 0.1:
            self._draw_box(img, cabin_centre, heading, cabin, (60, 55, 50), z0=0.3 + body_h)
        # Rear lights (or headlights for oncoming traffic), glowing at night and in glare.
        face = -1 if not oncoming else 1
        for side in (-1, 1):
            p = centre + fwd * face * (L / 2 + 0.01) + left * side * (W / 2 - 0.3) + [0, 0, 0.3 + body_h * 0.7]
            quad = np.array([p - left * 0.18 - [0, 0, 0.1], p + left * 0.18 - [0, 0, 0.1], p + left * 0.18 + [0, 0, 0.1],
                             p - left * 0.18 + [0, 0, 0.1]])
            lamp = (40, 40, 220) if not oncoming else (220, 235, 240)
            self._fill(img, quad, lamp)
            if night:
                self._fill(light_layer, quad, (40, 60, 255) if not oncoming else (255, 255, 255))

    def _glare(self, glow: np.ndarray, style: Style, rng: np.random.Generator) -> np.ndarray:
        """Dazzle: low sun or oncoming headlights near the horizon, with a broad halo."""
        h, w = glow.shape[:2]
        spots = np.zeros((h // 8 + 1, w // 8 + 1, 3), np.float32)
        for _ in range(int(rng.integers(1, 4))):
            cx = int(rng.uniform(0.2, 0.8) * w / 8)
            cy = int((self.horizon + rng.uniform(-0.05, 0.1) * h) / 8)
            r = max(int(rng.uniform(0.02, 0.05) * w / 8), 1)
            cv2.circle(spots, (cx, cy), r, (255.0, 255.0, 255.0), -1)
        halo = cv2.GaussianBlur(spots, (0, 0), 0.08 * w / 8) * 3.0 + spots
        return glow + cv2.resize(halo, (w, h), interpolation=cv2.INTER_LINEAR) * style.glare
