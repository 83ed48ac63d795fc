"""keep_candidates: selected — one pass per chunk that paints, scores and selects, keeping only the
images that are read, with the same tables byte for byte as the three-rule path."""

import hashlib
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from hdlane.core.errors import InputError
from hdlane.core.io import write_table
from hdlane.generator.synthesize import synthesize_chunk
from hdlane.generator.train import train_generator
from hdlane.surroundings.diversity import (candidate_index, fully_kept, fully_kept_scenes, image_similarity_chunk,
                                           random_images, select_images_chunk, synthetic_training_rows)
from hdlane.surroundings.selected_only import paint_and_select_chunk
from test_generator import TINY, source_pairs  # noqa: F401 (the fixture)

N_CANDIDATES, SEED = 8, 5
KS = [2, 3]
RUNS = [{"images": "diverse", "K": 2, "seed": 0, "scenes": "diverse"},
        {"images": "random", "K": 3, "seed": 1, "scenes": "random"}]


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture()
def painted_both_ways(source_pairs, tmp_path):  # noqa: F811
    train_generator(source_pairs, TINY, 0, tmp_path / "g.pt", tmp_path / "ck")
    scenes = pd.DataFrame({"frame_id": [f"src{i:06d}" for i in range(5)], "mask": [f"m{i}.png" for i in range(5)],
                           "chunk": [0, 1, 0, 1, 0], "diverse": [True, True, False, True, False],
                           "random": [False, True, True, False, True]})
    table = source_pairs.parent / "scenes.parquet"
    write_table(table, pa.Table.from_pandas(scenes))
    three, one = tmp_path / "three", tmp_path / "one"
    synthesize_chunk(tmp_path / "g.pt", table, 0, N_CANDIDATES, SEED, three / "candidates")
    image_similarity_chunk(three / "candidates", three / "similarity.parquet")
    for k in KS:
        select_images_chunk(three / "similarity.parquet", [k], "greedy_swap", SEED, three / f"K{k}.parquet")
    counts = paint_and_select_chunk(tmp_path / "g.pt", table, 0, N_CANDIDATES, SEED, KS, "greedy_swap", SEED, RUNS,
                                    1, one / "candidates", one / "similarity.parquet",
                                    [one / f"K{k}.parquet" for k in KS])
    return table, three, one, counts


def test_one_pass_writes_the_three_rule_tables_byte_for_byte_and_only_the_images_read(painted_both_ways):
    table, three, one, counts = painted_both_ways
    assert _digest(one / "similarity.parquet") == _digest(three / "similarity.parquet")
    for k in KS:
        assert _digest(one / f"K{k}.parquet") == _digest(three / f"K{k}.parquet")

    index = pd.read_parquet(one / "candidates" / "index.parquet")
    reference = pd.read_parquet(three / "candidates" / "index.parquet")
    assert list(index["seed"]) == list(reference["seed"])  # every candidate listed, repaintable from its seed
    scenes = pd.read_parquet(table).set_index("frame_id")
    selected = pd.read_parquet(one / "K2.parquet")
    whole = set(fully_kept_scenes(list(scenes.index), 1))
    for scene, rows in index.groupby("scene_id"):
        expected = set(range(N_CANDIDATES)) if scene in whole else set()
        if scenes.loc[scene, "diverse"]:
            expected |= set(selected.loc[selected["scene_id"] == scene, "candidate"])
        if scenes.loc[scene, "random"]:
            expected |= set(random_images(np.arange(N_CANDIDATES), scene, 3, 1, "test").tolist())
        assert set(rows.loc[rows["kept"], "candidate"]) == expected, scene
    on_disk = sorted(p.relative_to(one / "candidates") for p in (one / "candidates").rglob("*.png"))
    assert on_disk == sorted(map(type(on_disk[0]), index.loc[index["kept"], "path"]))
    for path in index.loc[index["kept"], "path"]:
        assert _digest(one / "candidates" / path) == _digest(three / "candidates" / path)  # the same pixels
    assert counts["kept"] == int(index["kept"].sum()) < len(index) == counts["painted"]

    # What label consistency and the Fig. 5 grid read: the scenes kept whole, and only those.
    assert set(fully_kept(candidate_index([one / "candidates"]))["scene_id"]) == whole & set(index["scene_id"])


def test_training_rows_read_the_kept_images_and_refuse_a_run_whose_images_were_not_kept(painted_both_ways):
    table, three, one, _ = painted_both_ways
    chunk0 = table.parent / "chunk0.parquet"  # the scenes the fixture painted
    write_table(chunk0, pa.Table.from_pandas(pd.read_parquet(table).query("chunk == 0"), preserve_index=False))
    table = chunk0
    for run in RUNS:
        args = (run["scenes"], run["images"], run["K"], run["seed"])
        kept = synthetic_training_rows(table, [one / "candidates"], one / "K2.parquet", *args)
        every = synthetic_training_rows(table, [three / "candidates"], three / "K2.parquet", *args)
        assert [r["frame_id"] for r in kept] == [r["frame_id"] for r in every]
        assert all(_digest(Path(a["image"])) == _digest(Path(b["image"]))
                   for a, b in zip(kept, every))
    # A random draw nobody asked for when painting: named, not a missing-file error later.
    with pytest.raises(InputError, match="was not kept"):
        synthetic_training_rows(table, [one / "candidates"], None, "random", "random", 3, 7)


def test_bad_runs_are_refused_before_anything_is_written(painted_both_ways, tmp_path):
    table = painted_both_ways[0]
    out = tmp_path / "bad"
    for runs, message in (([{"images": "diverse", "K": 4, "seed": 0, "scenes": "diverse"}], "lacks"),
                          ([{"images": "best", "K": 2, "seed": 0, "scenes": "diverse"}], "must be")):
        with pytest.raises(InputError, match=message):
            paint_and_select_chunk(tmp_path / "g.pt", table, 0, N_CANDIDATES, SEED, KS, "greedy_swap", SEED, runs, 1,
                                   out / "candidates", out / "similarity.parquet", [out / f"K{k}.parquet" for k in KS])
    assert not out.exists()
