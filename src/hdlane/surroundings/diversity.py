"""Surroundings diversity: the scenes to paint, pairwise MS-SSIM of each scene's candidates, the
diverse image core set per scene, and the generator's quality report.

Files:
- ``scenes.parquet``: ``frame_id, mask, chunk, diverse, random`` — the union of the diverse and the
  random scene selections (mask paths relative to the table's folder), each scene in one chunk.
- ``similarity/chunk<c>.parquet``: ``scene_id, a, b, ms_ssim`` for every candidate pair a < b.
- ``selected/K<k>/chunk<c>.parquet`` and the merged ``selected_images_K<k>.parquet``:
  ``scene_id, K, rank, candidate, gain, method`` — one set per K an experiment asks for, so a
  changed K_image reruns only the experiments that use it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from ..core.checks import check_number
from ..core.errors import InputError
from ..core.io import read_image, read_json, read_table, write_json, write_png, write_table


def scene_table(diverse_manifest: str | Path, random_manifest: str | Path, photos_index: str | Path,
                n_chunks: int, out: str | Path) -> int:
    diverse = read_table(diverse_manifest, {"frame_id": "scene id"}).to_pandas()["frame_id"]
    random = read_table(random_manifest, {"frame_id": "scene id"}).to_pandas()["frame_id"]
    photos = read_table(photos_index, {"frame_id": "frame id", "mask": "mask path"}).to_pandas().set_index("frame_id")
    ids = sorted(set(diverse) | set(random))
    missing = [f for f in ids if f not in photos.index]
    if missing:
        raise InputError(photos_index, f"selected scenes without a mask: {missing[:5]}")
    base_in, base_out = Path(photos_index).parent.resolve(), Path(out).parent.resolve()
    df = pd.DataFrame({
        "frame_id": ids,
        "mask": [os.path.relpath(base_in / photos.loc[f, "mask"], base_out) for f in ids],
        # Round-robin over the sorted ids: chunks stay balanced and a scene's chunk does not
        # depend on the order of the selections.
        "chunk": np.arange(len(ids), dtype=np.int32) % n_chunks,
        "diverse": [f in set(diverse) for f in ids],
        "random": [f in set(random) for f in ids],
    })
    if "attributes" in photos.columns:  # marking-attribute maps, for an attribute-conditioned generator
        df["attributes"] = [os.path.relpath(base_in / photos.loc[f, "attributes"], base_out) for f in ids]
    write_table(out, pa.Table.from_pandas(df, preserve_index=False))
    return len(df)


def load_candidates(chunk_dir: str | Path, analysis_height: int | None = None):
    """{scene id: (candidate indices, float tensor n x 3 x H x W in [0, 1])} of one synthesis chunk."""
    index = read_table(Path(chunk_dir) / "index.parquet", {"scene_id": "scene", "candidate": "index",
                                                           "path": "image path"}).to_pandas()
    out = {}
    for scene, rows in index.groupby("scene_id", sort=True):
        rows = rows.sort_values("candidate")
        images = []
        for p in rows["path"]:
            img = cv2.cvtColor(read_image(Path(chunk_dir) / p, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
            if analysis_height is not None and img.shape[0] != analysis_height:
                w = round(img.shape[1] * analysis_height / img.shape[0])
                img = cv2.resize(img, (w, analysis_height), interpolation=cv2.INTER_AREA)
            if images and img.shape != images[0].shape:
                raise InputError(Path(chunk_dir) / p, f"candidate of scene {scene} is {img.shape[1]} x {img.shape[0]} "
                                                      f"but {rows['path'].iloc[0]} is {images[0].shape[1]} x "
                                                      f"{images[0].shape[0]}; a scene's candidates must share one size")
            images.append(img)
        if not images:
            raise InputError(Path(chunk_dir) / "index.parquet", f"scene {scene} lists no candidate images")
        out[scene] = (rows["candidate"].to_numpy(), analysis_images(images, None))
    return out


def scene_similarity(scene: str, candidates: np.ndarray, images, device: str = "cpu") -> pd.DataFrame:
    """``scene_id, a, b, ms_ssim`` of every pair a < b of one scene's candidates (float tensor
    n x 3 x H x W in [0, 1], in candidate order), on the MS-SSIM path ``device`` names."""
    from ..selection.ms_ssim import all_pairs_ms_ssim

    matrix = all_pairs_ms_ssim(images, device).numpy()
    a, b = np.triu_indices(len(candidates), 1)
    return pd.DataFrame({"scene_id": scene, "a": candidates[a].astype(np.int32), "b": candidates[b].astype(np.int32),
                         "ms_ssim": matrix[a, b]})


def write_similarity(out: str | Path, frames: Sequence[pd.DataFrame], image_shape: tuple[int, int],
                     analysis_height: int | None, where: str | Path) -> int:
    from ..selection.ms_ssim import scale_weights

    if not frames:
        raise InputError(where, "no candidate images")
    write_table(out, pa.Table.from_pandas(pd.concat(frames, ignore_index=True), preserve_index=False),
                metadata={"scale_weights": scale_weights(*image_shape), "analysis_height": analysis_height})
    return sum(len(f) for f in frames)


def analysis_images(images_rgb: Sequence[np.ndarray], analysis_height: int | None):
    """uint8 RGB images (H x W x 3) as the float n x 3 x H' x W' tensor MS-SSIM reads: resized to
    ``analysis_height`` (area interpolation) when given."""
    import torch

    resized = []
    for img in images_rgb:
        if analysis_height is not None and img.shape[0] != analysis_height:
            w = round(img.shape[1] * analysis_height / img.shape[0])
            img = cv2.resize(img, (w, analysis_height), interpolation=cv2.INTER_AREA)
        resized.append(img)
    return torch.from_numpy(np.stack(resized)).permute(0, 3, 1, 2).float() / 255.0


def image_similarity_chunk(chunk_dir: str | Path, out: str | Path, analysis_height: int | None = None,
                           threads: int = 1, device: str = "cpu") -> int:
    import torch

    if analysis_height is not None:
        check_number("analysis_height", analysis_height, 11, integer=True)  # the 11-tap window
    check_number("threads", threads, 1, integer=True)
    torch.set_num_threads(max(1, threads))
    frames, shape = [], None
    for n, (scene, (cands, images)) in enumerate(load_candidates(chunk_dir, analysis_height).items(), 1):
        shape = images.shape[2:]
        frames.append(scene_similarity(scene, cands, images, device))
        print(f"scene {n} {scene}: {len(frames[-1])} pairs, mean MS-SSIM {frames[-1]['ms_ssim'].mean():.3f}",
              flush=True)
    return write_similarity(out, frames, shape, analysis_height, chunk_dir)


def scene_matrix(rows: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(candidate indices, n x n MS-SSIM with ones on the diagonal) of one scene's pair rows."""
    cands = np.union1d(rows["a"], rows["b"])
    pos = {c: i for i, c in enumerate(cands)}
    m = np.eye(len(cands))
    ia, ib = rows["a"].map(pos).to_numpy(), rows["b"].map(pos).to_numpy()
    m[ia, ib] = m[ib, ia] = rows["ms_ssim"].to_numpy()
    return cands, m


def similarity_matrices(path: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{scene id: (candidate indices, n x n MS-SSIM with ones on the diagonal)}."""
    table = read_table(path, {"scene_id": "scene", "a": "candidate", "b": "candidate", "ms_ssim": "similarity"})
    return {scene: scene_matrix(rows) for scene, rows in table.to_pandas().groupby("scene_id", sort=True)}


def select_scene(scene: str, cands: np.ndarray, m: np.ndarray, k: int, method: str, seed: int,
                 where: str | Path) -> list[dict[str, Any]]:
    """The K-image diverse core set of one scene (``select_diverse`` on 1 - MS-SSIM), as rows."""
    from ..selection.core_set import select_diverse

    if k > len(cands):
        raise InputError(where, f"K_image {k} is larger than the {len(cands)} candidates of {scene}")
    chosen, gains = select_diverse(m, k, kind="similarity", method=method, seed=seed, return_gains=True)
    return [{"scene_id": scene, "K": k, "rank": r + 1, "candidate": int(cands[c]), "gain": float(g), "method": method}
            for r, (c, g) in enumerate(zip(chosen, gains))]


def select_images_chunk(similarity: str | Path, ks: Sequence[int], method: str, seed: int, out: str | Path) -> int:
    """Per scene and per K, ``select_diverse`` on 1 - MS-SSIM."""
    for i, k in enumerate(ks):
        check_number(f"ks[{i}]", k, 1, integer=True)
    rows = []
    for scene, (cands, m) in similarity_matrices(similarity).items():
        for k in sorted(set(ks)):
            rows.extend(select_scene(scene, cands, m, k, method, seed, similarity))
    write_table(out, pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False))
    return len(rows)


def merge_selected(parts: Sequence[str | Path], out: str | Path) -> int:
    table = pa.concat_tables([read_table(p, {"scene_id": "scene", "K": "K", "candidate": "candidate"})
                              for p in parts])
    df = table.to_pandas().sort_values(["K", "scene_id", "rank"], kind="stable")
    write_table(out, pa.Table.from_pandas(df, preserve_index=False))
    return len(df)


def candidate_index(chunk_dirs: Sequence[str | Path]) -> pd.DataFrame:
    """The index tables of synthesis chunks in one frame, with each row's chunk folder as ``root``.

    ``kept`` says whether a candidate's image is on disk: always, unless the chunk was painted with
    ``keep_candidates: selected`` (:mod:`.selected_only`), which lists every candidate and its seed
    but keeps only the selected images and those of its fully kept scenes."""
    frames = []
    for d in chunk_dirs:
        frame = read_table(Path(d) / "index.parquet", {"scene_id": "scene", "candidate": "index",
                                                       "path": "image path"}).to_pandas().assign(root=str(d))
        if "kept" not in frame.columns:
            frame["kept"] = True
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def fully_kept(index: pd.DataFrame) -> pd.DataFrame:
    """The rows of the scenes whose every candidate image is on disk (every scene, unless the
    chunks kept only the selected images): what label consistency and the Fig. 5 grid read."""
    whole = index.groupby("scene_id")["kept"].transform("all")
    return index[whole.astype(bool)]


def fully_kept_scenes(scene_ids: Sequence[str], n: int) -> list[str]:
    """The ``n`` scenes, spread evenly over the sorted ids, whose candidates ``keep_candidates:
    selected`` keeps whole (for label consistency and the Fig. 5 grid)."""
    ids = sorted(scene_ids)
    if n <= 0 or not ids:
        return []
    return [ids[i] for i in sorted(set(np.linspace(0, len(ids) - 1, min(n, len(ids))).astype(int)))]


def random_images(candidates: np.ndarray, scene_id: str, k: int, seed: int, where: str | Path) -> np.ndarray:
    """The k candidates a random-images experiment takes of one scene (seeded by the run seed and
    the scene id), sorted."""
    import hashlib

    digest = hashlib.sha256(f"{seed}/{scene_id}".encode()).digest()
    rng = np.random.default_rng(int.from_bytes(digest[:8], "little"))
    if k > len(candidates):
        raise InputError(where, f"K_image {k} is larger than the {len(candidates)} candidates of {scene_id}")
    return np.sort(rng.choice(candidates, size=k, replace=False))


def synthetic_training_rows(scenes: str | Path, chunk_dirs: Sequence[str | Path], selected: str | Path | None,
                            scene_set: str, images: str, k: int, seed: int) -> list[dict[str, Any]]:
    """(frame id, image path, mask path) rows of one synthetic experiment, paths absolute.

    ``scene_set`` picks the diverse or random scenes; ``images`` the diverse selection of size k or
    k candidates drawn at random (seeded by the run seed and the scene id)."""
    table = read_table(scenes, {"frame_id": "scene", "mask": "mask", scene_set: "scene set flag"}).to_pandas()
    table = table[table[scene_set]]
    base = Path(scenes).parent
    index = candidate_index(chunk_dirs)
    index = index.set_index(["scene_id", "candidate"]).sort_index()
    if images == "diverse":
        if selected is None:
            raise InputError(scenes, "diverse images need the selected-images manifest")
        chosen = read_table(selected).to_pandas()
        chosen = chosen[chosen["K"] == k]
    rows = []
    for r in table.itertuples():
        if r.frame_id not in index.index.get_level_values(0):
            raise InputError(scenes, f"scene {r.frame_id} has no candidate images")
        cands = index.loc[r.frame_id].index.to_numpy()
        if images == "diverse":
            picks = chosen.loc[chosen["scene_id"] == r.frame_id, "candidate"].to_numpy()
            if len(picks) != k:
                raise InputError(selected, f"scene {r.frame_id} has {len(picks)} selected images for K={k}")
        else:
            picks = random_images(cands, r.frame_id, k, seed, scenes)
        for c in picks:
            entry = index.loc[(r.frame_id, int(c))]
            if not entry["kept"]:
                raise InputError(Path(entry["root"]) / "index.parquet",
                                 f"candidate {int(c)} of scene {r.frame_id} was not kept (keep_candidates: selected "
                                 "keeps only the images the config's experiments select; repaint with the "
                                 "experiment in the config, or keep_candidates: all)")
            rows.append({"frame_id": f"{r.frame_id}_{int(c):03d}", "scene_id": r.frame_id, "candidate": int(c),
                         "image": str(Path(entry["root"]) / entry["path"]), "label": str(base / r.mask)})
    return rows


def lane_contrast(image_rgb: np.ndarray, label: np.ndarray, band: int = 3) -> float:
    """Mean luminance on lane pixels minus that of the background within ``band`` px of a lane:
    positive when painted markings lie on the label (markings are brighter than asphalt)."""
    lum = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)
    lanes = label > 0
    if not lanes.any():
        return float("nan")
    near = cv2.dilate(lanes.astype(np.uint8), np.ones((1, 2 * band + 1), np.uint8)).astype(bool) & ~lanes
    return float(lum[lanes].mean() - lum[near].mean()) if near.any() else float("nan")


def surroundings_report(scenes: str | Path, chunk_dirs: Sequence[str | Path], similarity: Sequence[str | Path],
                        photos_index: str | Path, out_grid: str | Path, out_json: str | Path,
                        n_scenes: int = 6, n_seeds: int = 6, n_source_pairs: int = 30, seed: int = 0,
                        label_consistency: str | Path | None = None, generator: str = "") -> dict:
    """Fig. 5-like grid (scenes x seeds, label first) and download-free quality numbers:
    mean pairwise MS-SSIM within a scene's candidates vs between random source photos, the
    lane contrast of painted images vs source photos and, given its JSON
    (:func:`hdlane.label_consistency.label_consistency`), the label consistency."""
    from ..generator.inputs import label_tile, load_label
    from ..selection.ms_ssim import pairwise_ms_ssim

    table = read_table(scenes).to_pandas()
    base = Path(scenes).parent
    listed = candidate_index(chunk_dirs)
    n_scenes, n_images = len(table), len(listed)
    # The grid and the contrasts read the scenes kept whole (every scene, unless keep_candidates: selected).
    index = fully_kept(listed)
    if index.empty:
        raise InputError(chunk_dirs[0], "no scene keeps all its candidates: nothing to draw the grid from")
    table = table[table["frame_id"].isin(set(index["scene_id"]))]
    within = pd.concat([read_table(p).to_pandas() for p in similarity])
    per_scene = within.groupby("scene_id")["ms_ssim"].mean()

    first = read_image(Path(index["root"].iloc[0]) / index["path"].iloc[0], cv2.IMREAD_COLOR)
    h, w = first.shape[:2]
    contrasts, source_contrasts = [], []
    for r in table.itertuples():
        label = load_label(base / r.mask, w, h)
        for e in index[index["scene_id"] == r.frame_id].head(5).itertuples():
            img = cv2.cvtColor(read_image(Path(e.root) / e.path, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
            contrasts.append(lane_contrast(img, label))

    photos = read_table(photos_index, {"photo": "photo", "mask": "mask"}).to_pandas()
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(photos), size=min(len(photos), 2 * n_source_pairs), replace=False)
    src_images = []
    for i in pick:
        row = photos.iloc[i]
        img = cv2.resize(read_image(Path(photos_index).parent / row["photo"], cv2.IMREAD_COLOR), (w, h),
                         interpolation=cv2.INTER_AREA)
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
        src_images.append(img)
        source_contrasts.append(lane_contrast(img, load_label(Path(photos_index).parent / row["mask"], w, h)))
    src = analysis_images(src_images, None)
    src_matrix = pairwise_ms_ssim(src).numpy()
    iu = np.triu_indices(len(src_images), 1)

    # The grid: the scenes spread over the table, the first n_seeds candidates of each.
    rows = []
    shown = table.iloc[np.linspace(0, len(table) - 1, min(n_scenes, len(table))).astype(int)]
    for r in shown.itertuples():
        label = load_label(base / r.mask, w, h)
        tiles = [label_tile(label)]
        for e in index[index["scene_id"] == r.frame_id].sort_values("candidate").head(n_seeds).itertuples():
            tiles.append(read_image(Path(e.root) / e.path, cv2.IMREAD_COLOR))
        while len(tiles) < n_seeds + 1:
            tiles.append(np.zeros_like(tiles[0]))
        rows.append(np.concatenate([np.pad(t, ((1, 1), (1, 1), (0, 0))) for t in tiles], axis=1))
    write_png(out_grid, np.concatenate(rows, axis=0))

    stats = {
        "generator": generator, "n_scenes": int(n_scenes), "n_images": int(n_images),
        "n_scenes_drawn": int(len(table)), "image_size": [w, h],
        "ms_ssim_within_scene_mean": float(per_scene.mean()),
        "ms_ssim_within_scene_range": [float(per_scene.min()), float(per_scene.max())],
        "ms_ssim_between_source_photos_mean": float(src_matrix[iu].mean()),
        "lane_contrast_generated_mean": float(np.nanmean(contrasts)),
        "lane_contrast_generated_positive_share": float(np.mean(np.asarray(contrasts)[~np.isnan(contrasts)] > 0)),
        "lane_contrast_source_mean": float(np.nanmean(source_contrasts)),
        "note": "MS-SSIM within a scene: lower = more diverse surroundings on the same lanes; between random source "
                "photos is the reference spread of the real source. Lane contrast: luminance on the lane label minus "
                "the 3-px band beside it (markings brighter than asphalt give a positive value).",
    }
    if label_consistency is not None:
        stats["label_consistency"] = read_json(label_consistency)
    write_json(out_json, stats)
    return stats
