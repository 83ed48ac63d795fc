"""One entry point that builds a run's training manifest and its validation manifest from the
inputs the workflow hands it, branching on the kind of training data here rather than in a script.

The validation split is always the one *of the training domain*: held-out source frames for
``source`` and ``synthetic`` runs, the target's own ``val`` split for ``target`` runs (CULane
``list/val_gt.txt``, TuSimple ``label_data_val.json``). No test list is opened.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..core.io import read_table, table_metadata
from ..datasets import split_files
from ..world.camera import Camera
from .data import (manifest_from_culane_list, manifest_from_source, manifest_from_synthetic, manifest_of_target_images,
                   val_from_culane, val_from_source, val_from_tusimple)


def build_training_sets(spec: dict[str, Any], inputs: dict[str, Any], out_train: str | Path,
                        out_val: str | Path) -> dict[str, int]:
    """The run's training manifest and its domain's validation manifest; the cut they are read
    with is the domain's (``crop.json``), not theirs."""
    camera = inputs.get("camera")
    val_args = (spec["val_fraction"], spec["val_block"], spec["val_seed"])
    if spec["train"] == "target":
        files = split_files(spec["kind"], inputs["root"])
        n_train = manifest_from_culane_list(inputs["root"], files["train"], out_train)
        reader = val_from_culane if spec["kind"] == "culane" else val_from_tusimple
        n_val = reader(inputs["root"], files["val"], out_val)
        return {"train": n_train, "val": n_val}
    if spec["train"] == "source":
        n_train = manifest_from_source(inputs["photos"], inputs["frames"], out_train, *val_args)
    elif spec["train"] == "scene_photos":  # the photos of a scene set's masks, unpainted
        only = set(read_table(inputs["scenes"], {"frame_id": "scene id"}).column("frame_id").to_pylist())
        n_train = manifest_from_source(inputs["photos"], inputs["frames"], out_train, *val_args, only=only)
    else:
        with_source = dict(zip(("val_fraction", "val_block", "val_seed"), val_args)) \
            if spec.get("with_source_photos") else None
        n_train = manifest_from_synthetic(inputs["scenes"], inputs["candidates"], inputs.get("selected"),
                                          inputs["frames"], spec["scenes"], spec["images"], spec["K_image"],
                                          spec["seed"], out_train, photos_index=inputs["photos"],
                                          with_source=with_source)
    n_val = val_from_source(inputs["photos"], inputs["frames"], _camera_size(camera, inputs["frames"]), out_val,
                            *val_args)
    return {"train": n_train, "val": n_val}


def _camera_size(camera: str | Path | None, frames: str | Path) -> tuple[int, int]:
    """Pixel size the ``.lines.txt`` of a source's frames are in: its camera's, or (a benchmark
    source of a real dataset root, which has no camera) the size its frames table records."""
    if camera:
        cam = Camera.load(camera)
        return cam.width, cam.height
    table = read_table(frames)
    return int(table_metadata(table, "hdlane:camera_width")), int(table_metadata(table, "hdlane:camera_height"))


def build_adaptation_set(kind: str, root: str | Path, out: str | Path) -> int:
    """The unlabelled target images of a domain-adaptation run (read with the target's own cut)."""
    return manifest_of_target_images(kind, root, out)
