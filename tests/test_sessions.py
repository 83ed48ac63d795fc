"""A source drive of sessions: contiguous stretches of the route, each with its own look drawn once,
frames jittered around it; targets keep a style per frame."""

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT
from hdlane.config import load_config
from hdlane.core.errors import InputError
from hdlane.photos.domain import plan_photos
from hdlane.photos.style import StyleSpace, sample_style, session_frame_style, session_lengths
from hdlane.world.build import build_world

# What one session fixes (a drive's day, district and camera) and what varies frame by frame.
SESSION_FIXED = ("style_lighting", "style_ground")
SESSION_LEVEL = ("style_asphalt", "style_roadside_density", "style_marking_fade", "style_exposure", "style_noise")


def _plan(tmp_path, domain_name="source", **render):
    config = load_config(ROOT / "config" / "config.yaml")
    domain = config["domains"][domain_name]
    domain["poses"]["n_frames"] = 240
    domain["render"].update(render)
    work = tmp_path / domain_name
    work.mkdir()
    build_world(domain, config["tile_size_m"], work / "tiles", work / "poses.parquet", work / "camera.yaml",
                domain["frame_prefix"])
    if domain["kind"] != "source":
        domain["benchmark"].update(n_test=60, n_val=10, n_train=20)
    drawing = {"n_chunks", "width", "height", "line_width_px", "n_rows", "row_top", "culane_row_step"}
    plan_photos(domain, work / "tiles", work / "poses.parquet", work / "camera.yaml", work / "plan.parquet",
                {k: v for k, v in config["masks"].items() if k not in drawing})  # as the workflow passes it
    return pd.read_parquet(work / "plan.parquet")


def test_sessions_are_contiguous_stretches_of_the_drive_sharing_their_look(tmp_path):
    plan = _plan(tmp_path, sessions=5)
    assert sorted(plan["session"].unique()) == [0, 1, 2, 3, 4]
    assert (np.diff(plan["session"].to_numpy()) >= 0).all()  # in frame (= route) order: no session comes back
    assert (plan["frame_id"] == sorted(plan["frame_id"])).all()
    spread_within = {k: [] for k in SESSION_LEVEL}
    means = {k: [] for k in SESSION_LEVEL}
    for _, frames in plan.groupby("session"):
        for key in SESSION_FIXED:
            assert frames[key].nunique() == 1, key  # one lighting and one ground per session
        for key in SESSION_LEVEL:
            spread_within[key].append(frames[key].std())
            means[key].append(frames[key].mean())
    space = StyleSpace.from_dict(load_config(ROOT / "config" / "config.yaml")["domains"]["source"]["render"]["style"])
    for key in SESSION_LEVEL:
        low, high = sorted(getattr(space, key.removeprefix("style_")))
        assert np.mean(spread_within[key]) < 0.2 * (high - low), key  # frames stay near their session's look
    # Consecutive sessions differ: a new drive, a new look (asphalt and roadside density, at least).
    for key in ("style_asphalt", "style_roadside_density"):
        assert min(abs(np.diff(means[key]))) > 0.0 and np.std(means[key]) > 2 * np.mean(spread_within[key]), key


def test_per_frame_styles_without_sessions_and_for_targets(tmp_path):
    plan = _plan(tmp_path, sessions=None)
    assert (plan["session"] == -1).all()
    # drawn independently: neighbouring frames differ as much as any two (no session structure)
    asphalt = plan["style_asphalt"].to_numpy()
    assert np.std(np.diff(asphalt)) > 1.2 * np.std(asphalt)
    target = _plan(tmp_path, "culane")
    assert (target["session"] == -1).all()


def test_session_lengths_cover_the_drive_and_refuse_more_sessions_than_frames():
    rng = np.random.default_rng(0)
    lengths = session_lengths(600, 5, rng)
    assert lengths.sum() == 600 and len(lengths) == 5 and lengths.min() >= 1 and len(set(lengths)) > 1
    assert session_lengths(3, 3, rng).tolist() == [1, 1, 1]
    with pytest.raises(InputError, match="render.sessions.*4 sessions for a drive of 3 frames"):
        session_lengths(3, 4, rng)


def test_frame_style_stays_in_the_style_space():
    space = StyleSpace.from_dict({"lighting": {"day": 1.0}, "asphalt": [85.0, 110.0], "vehicles": [0, 2]})
    rng = np.random.default_rng(1)
    look = sample_style(space, rng)
    frames = [session_frame_style(look, space, rng, jitter=1.0) for _ in range(200)]
    assert all(85.0 <= f.asphalt <= 110.0 and 0 <= f.n_vehicles <= 2 for f in frames)
    assert {f.lighting for f in frames} == {"day"} and len({f.seed for f in frames}) == 200
