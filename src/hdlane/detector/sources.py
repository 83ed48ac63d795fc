"""What ``hdlane detect`` reads: image files and video files (OpenCV), as one stream of frames.

A folder is searched recursively for both; a single video file may be given instead. Each frame
has an output name: an image keeps its path relative to the folder, frame i of a video is
``<video path without suffix>/<i:06d>.jpg`` (so the CULane files mirror it as
``<video>/<i:06d>.lines.txt`` and TuSimple's ``raw_file`` names it). Frame counts of videos come
from the container and may be estimates; they only feed the progress line.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from ..core.errors import InputError, OutputError
from ..core.io import read_image

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")


@dataclass(frozen=True)
class Input:
    rel: Path           # relative to the root
    video: bool
    frames: int         # 1 for an image; a video's frame count as its container states it
    fps: float = 0.0    # a video's frame rate (for its overlay video)


def find_images(folder: str | Path) -> list[Path]:
    """Every image under ``folder`` (recursively, by suffix), as sorted paths relative to it."""
    _, inputs = find_inputs(folder, videos=False)
    return [i.rel for i in inputs]


def _open(path: Path) -> tuple[cv2.VideoCapture, float, int]:
    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise InputError(path, "not a readable video (OpenCV cannot open it: damaged, or a codec it lacks)")
    fps = float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
    return capture, fps, count


def find_inputs(path: str | Path, videos: bool = True) -> tuple[Path, list[Input]]:
    """(root, the images and videos to read, sorted by path). ``path`` is a folder (searched
    recursively) or one video file. Every video is opened here, so an unreadable one stops the
    run before anything is written."""
    path = Path(path)
    if path.is_file() and videos and path.suffix.lower() in VIDEO_SUFFIXES:
        root, files = path.parent, [path.relative_to(path.parent)]
    elif path.is_dir():
        root = path
        suffixes = IMAGE_SUFFIXES + (VIDEO_SUFFIXES if videos else ())
        files = sorted(p.relative_to(path) for p in path.rglob("*") if p.suffix.lower() in suffixes and p.is_file())
    elif not path.exists():
        raise InputError(path, f"{'folder of images or video' if videos else 'image folder'} does not exist")
    else:
        raise InputError(path, f"is neither a folder nor a video ({', '.join(VIDEO_SUFFIXES)})" if videos
                         else "is not a folder")
    if not files:
        kinds = ", ".join(IMAGE_SUFFIXES + (VIDEO_SUFFIXES if videos else ()))
        raise InputError(path, f"has no images{' or videos' if videos else ''} ({kinds})")
    inputs = []
    for rel in files:
        if rel.suffix.lower() in VIDEO_SUFFIXES:
            capture, fps, count = _open(root / rel)
            ok, _ = capture.read()
            capture.release()
            if not ok:
                raise InputError(root / rel, "not a readable video (OpenCV opens it but decodes no frame)")
            inputs.append(Input(rel, True, max(count, 1), fps))
        else:
            inputs.append(Input(rel, False, 1))
    return root, inputs


def frame_name(item: Input, index: int) -> Path:
    return item.rel.with_suffix("") / f"{index:06d}.jpg" if item.video else item.rel


def frames(root: Path, inputs: list[Input]) -> Iterator[tuple[Input, Path, np.ndarray]]:
    """(input, output name, BGR frame) of every image and every frame of every video, in order."""
    for item in inputs:
        if not item.video:
            yield item, item.rel, read_image(root / item.rel, cv2.IMREAD_COLOR)
            continue
        capture, _, _ = _open(root / item.rel)
        try:
            index = 0
            while True:
                ok, frame = capture.read()
                if not ok:
                    break
                yield item, frame_name(item, index), frame
                index += 1
        finally:
            capture.release()
        if index == 0:
            raise InputError(root / item.rel, "not a readable video (no frame decoded)")


class OverlayVideos:
    """One overlay video per input video (``<out>/overlay/<video path>.mp4``, MPEG-4 Part 2, at
    the input's frame rate), written frame by frame."""

    def __init__(self, out_dir: Path):
        self.out_dir = out_dir
        self.writers: dict[Path, cv2.VideoWriter] = {}

    def write(self, item: Input, frame: np.ndarray) -> None:
        writer = self.writers.get(item.rel)
        if writer is None:
            target = self.out_dir / item.rel.with_suffix(".mp4")
            target.parent.mkdir(parents=True, exist_ok=True)
            writer = cv2.VideoWriter(str(target), cv2.VideoWriter_fourcc(*"mp4v"), item.fps or 25.0,
                                     (frame.shape[1], frame.shape[0]))
            if not writer.isOpened():
                raise OutputError(target, "OpenCV cannot write an MPEG-4 video here (no mp4v encoder?)")
            self.writers[item.rel] = writer
        writer.write(frame)

    def close(self) -> None:
        for writer in self.writers.values():
            writer.release()
        self.writers.clear()


class Progress:
    """A progress line every ``every`` frames and at the end: frames done of the total, frames/s,
    time left (an estimate where video frame counts are)."""

    def __init__(self, total: int, every: int):
        self.total, self.every, self.done, self.t0 = total, every, 0, time.perf_counter()

    def step(self, n: int) -> None:
        before, self.done = self.done, self.done + n
        if not self.every or (self.done // self.every == before // self.every and self.done < self.total):
            return
        elapsed = max(time.perf_counter() - self.t0, 1e-9)
        rate = self.done / elapsed
        left = max(self.total - self.done, 0) / rate if rate > 0 else 0.0
        print(f"detect: {self.done}/{self.total} frames ({rate:.1f} frames/s, {left:.0f} s left)", flush=True)
