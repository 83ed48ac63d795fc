"""The photo renderer: labels on paint, lighting, occluders, determinism."""

import numpy as np
import pytest

from hdlane.world.camera import Camera
from hdlane.masks.from_map import MaskProjector, MaskSpec
from hdlane.photos.render import SceneRenderer
from hdlane.photos.style import Style, StyleSpace, sample_style

from conftest import straight_road_features

OFFSETS = (5.4, 1.8, -1.8, -5.4)


def _road(pattern="solid"):
    features = straight_road_features(OFFSETS)
    for r in features.records:
        if r["layer"] == "marking":
            r["pattern"] = pattern
            r["dash_length_m"], r["gap_length_m"], r["dash_phase_m"] = 3.0, 6.0, 0.0
    x = np.arange(-50.0, 201.0, 5.0)
    outline = np.concatenate([np.stack([x, np.full_like(x, 8.0), 0 * x], 1),
                              np.stack([x[::-1], np.full_like(x, -8.0), 0 * x], 1)])
    features.add(np.concatenate([outline, outline[:1]]), feature_id="t:surface", layer="road_surface",
                 kind="surface", pattern="none", color="other")
    features.add(np.stack([x, np.full_like(x, 9.0), 0 * x], 1), feature_id="t:edge", layer="road_edge",
                 kind="road_border", pattern="none")
    return features


CAM = Camera.from_convention(640, 240, 70.0, 1.5, 2.0)
CLEAN = Style(lighting="day", sun=1.0, ambient=1.0, asphalt=90.0, marking_fade=0.0, n_vehicles=0, n_shadows=0,
              shadow_strength=0.0, roadside_density=0.0, noise=0.0, exposure=1.0, seed=3)


def _render(features, style, rotation=np.eye(3), translation=np.zeros(3)):
    return SceneRenderer(features, CAM, CAM.width, CAM.height, seed=1).render(rotation, translation, style)


def _label_points(features, rows):
    projector = MaskProjector(features, CAM, MaskSpec(width=CAM.width, height=CAM.height))
    return projector.camera_lanes(np.eye(3), np.zeros(3), rows)


def test_labels_lie_on_painted_markings_in_day_frames():
    features = _road("solid")
    image = _render(features, CLEAN).astype(float).mean(axis=2)
    rows = np.arange(140, 239, 2.0)
    lanes = _label_points(features, rows)
    assert len(lanes) == 4
    on, between = [], []
    for _, xs, _ in lanes:
        ok = np.isfinite(xs)
        on += list(image[rows[ok].astype(int), np.round(xs[ok]).astype(int)])
    ego_left, ego_right = lanes[1][1], lanes[2][1]
    mid = 0.5 * (ego_left + ego_right)
    ok = np.isfinite(mid)
    between = image[rows[ok].astype(int), np.round(mid[ok]).astype(int)]
    assert np.mean(np.array(on) > 170) > 0.9  # marking-coloured (white paint)
    assert np.mean(between) < 120  # asphalt


def test_dashes_follow_the_pattern_along_the_line():
    features = _road("dashed")
    image = _render(features, CLEAN).astype(float).mean(axis=2)
    rows = np.arange(130, 239, 1.0)
    _, xs, _ = _label_points(features, rows)[2]  # ego right
    ok = np.isfinite(xs)
    values = image[rows[ok].astype(int), np.round(xs[ok]).astype(int)]
    bright = values > 170
    assert 0.15 < bright.mean() < 0.75  # dashes and gaps both present
    assert np.count_nonzero(np.diff(bright.astype(int))) >= 4


def test_night_is_dark_and_worn_paint_is_faint():
    features = _road("solid")
    day = _render(features, CLEAN)
    night = _render(features, Style(**{**CLEAN.record(), "lighting": "night", "sun": 0.0, "ambient": 0.12}))
    assert night.mean() < 0.5 * day.mean()
    worn = _render(features, Style(**{**CLEAN.record(), "marking_fade": 0.95})).astype(float).mean(axis=2)
    fresh = day.astype(float).mean(axis=2)
    rows = np.arange(200, 239, 2.0)
    _, xs, _ = _label_points(features, rows)[1]
    ok = np.isfinite(xs)
    at = (rows[ok].astype(int), np.round(xs[ok]).astype(int))
    assert worn[at].mean() < fresh[at].mean() - 60


def test_vehicles_occlude_the_road():
    features = _road("solid")
    empty = _render(features, CLEAN)
    crowded = _render(features, Style(**{**CLEAN.record(), "n_vehicles": 6}))
    changed = np.abs(crowded.astype(int) - empty.astype(int)).max(axis=2) > 30
    assert changed[CAM.height // 3:].mean() > 0.03


def test_rendering_is_seeded_and_deterministic():
    features = _road("dashed")
    space = StyleSpace.from_dict({"lighting": {"day": 1, "night": 1}, "vehicles": [1, 4], "shadow_probability": 1.0})
    a = sample_style(space, np.random.default_rng(5))
    b = sample_style(space, np.random.default_rng(5))
    assert a == b
    np.testing.assert_array_equal(_render(features, a), _render(features, b))
    c = sample_style(space, np.random.default_rng(6))
    assert not np.array_equal(_render(features, a), _render(features, c))


def test_style_space_rejects_unknown_lighting():
    from hdlane.core.errors import InputError

    with pytest.raises(InputError, match="render.style.lighting: .*'foggy' was unexpected"):
        StyleSpace.from_dict({"lighting": {"foggy": 1.0}})


def test_roadside_objects_never_stand_on_a_lane_of_a_crossing_road():
    """The edge of one road faces the lanes of a road crossing it (junctions; real maps): objects
    placed from that edge must keep off those lanes, and still line the rest of the edge."""
    features = _road()
    y = np.arange(-100.0, 101.0, 5.0)
    for k, offset in enumerate((1.75, -1.75)):  # a two-lane road crossing at x = 60
        features.add(np.stack([np.full_like(y, 60.0 + offset), y, 0 * y], 1), feature_id=f"t:cross{k}",
                     layer="lane_centerline", kind="lane", pattern="none", lane_id=f"t:cross{k}")
    renderer = SceneRenderer(features, CAM, CAM.width, CAM.height, seed=1)
    objects = renderer.objects
    assert len(objects) > 20
    lanes = [c for r, c in zip(features.records, features.coords) if r["layer"] == "lane_centerline"]
    dense = np.concatenate([np.stack([np.interp(np.arange(0, len(c) - 1, 0.05), np.arange(len(c)), c[:, j])
                                      for j in range(2)], 1) for c in lanes])
    for obj in objects:
        heading, length, width = obj["heading"], obj["length"], obj["width"]
        if obj["kind"] in ("tree", "lamp"):
            length = width = 0.0
        a, b = np.meshgrid(np.linspace(-0.5, 0.5, 9) * length, np.linspace(-0.5, 0.5, 9) * width)
        x = obj["x"] + a * np.cos(heading) - b * np.sin(heading)
        yy = obj["y"] + a * np.sin(heading) + b * np.cos(heading)
        nearest = np.min(np.hypot(x.ravel()[:, None] - dense[None, :, 0], yy.ravel()[:, None] - dense[None, :, 1]))
        assert nearest > 1.75, (obj["kind"], obj["x"], obj["y"], nearest)
    assert (np.abs(objects["x"] - 140.0) < 20.0).any()  # away from the crossing the edge is still lined


def test_roadside_objects_across_the_horizon_are_lit_as_a_whole():
    """An object is lit by the light where it stands, not by the sky's light above the horizon and
    the ground's below it (that split drew a hard line across every building at dusk and night)."""
    features = _road()
    style = Style(**{**CLEAN.record(), "lighting": "dusk", "sun": 0.45, "ambient": 0.55, "roadside_density": 1.0})
    renderer = SceneRenderer(features, CAM, CAM.width, CAM.height, seed=1)
    image = renderer.render(np.eye(3), np.zeros(3), style).astype(float).mean(axis=2)
    day = renderer.render(np.eye(3), np.zeros(3), Style(**{**style.record(), "lighting": "day", "sun": 1.0,
                                                           "ambient": 1.0})).astype(float).mean(axis=2)
    covered = renderer._object_light >= 0
    horizon = int(round(renderer.horizon))
    above, below = horizon - 4, horizon + 3
    cols = covered[above] & covered[below] & (np.abs(day[above] - day[below]) < 2)  # one face, same paint
    assert cols.sum() > 10
    ratio = np.median(image[below, cols] / np.maximum(image[above, cols], 1))
    assert 0.9 < ratio < 1.1, ratio


def test_the_occluder_mask_is_the_vehicles_pixels_and_not_their_shadows():
    features = _road("solid")
    renderer = SceneRenderer(features, CAM, CAM.width, CAM.height, seed=1)
    empty = renderer.render(np.eye(3), np.zeros(3), CLEAN)
    assert renderer.occluders.shape == (CAM.height, CAM.width) and renderer.occluders.dtype == np.uint8
    assert renderer.occluders.max() == 0
    crowded = renderer.render(np.eye(3), np.zeros(3), Style(**{**CLEAN.record(), "n_vehicles": 6}))
    occluded = renderer.occluders.astype(bool)
    difference = np.abs(crowded.astype(int) - empty.astype(int)).max(axis=2)
    assert occluded.mean() > 0.01
    # the mask is where vehicles were painted over the road (a grey car is close to the asphalt) ...
    assert (difference[occluded] > 12).mean() > 0.9
    # ... and not their shadows, which darken the road but hide no paint
    assert ((difference > 30) & ~occluded).sum() > 0.05 * occluded.sum()
    # rendered larger and downsampled, the mask has the photo's size
    big = SceneRenderer(features, CAM, CAM.width // 2, CAM.height // 2, supersample=2, seed=1)
    big.render(np.eye(3), np.zeros(3), Style(**{**CLEAN.record(), "n_vehicles": 6}))
    assert big.occluders.shape == (CAM.height // 2, CAM.width // 2)
    assert abs(big.occluders.mean() - occluded.mean()) < 0.3 * occluded.mean()
