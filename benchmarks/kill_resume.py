"""Crash consistency: SIGKILL the whole pipeline at seeded random moments, rerun after each kill,
and compare the result with an uninterrupted run's.

    python benchmarks/kill_resume.py WORKDIR [--target T ...] [--configfile F ...] [--kills 10] [--seed 0]

Runs the workflow once without interruption in ``WORKDIR/reference`` (its wall time T sets the
scale), then in ``WORKDIR/killed``: starts the same command, sends SIGKILL to Snakemake's whole
process group (Snakemake and every job it started, as a power loss or the OOM killer would) after a
seeded random delay, unlocks, and starts it again — until ``--kills`` kills have landed — then lets
it finish. Each delay is a restart's start-up time plus U(0.5, 1.5) x T / kills, so the kills fall in
every stage, mid-write included (the jobs in flight at each kill are read off Snakemake's
incomplete-output markers and printed).

Prints one row per kill (delay, jobs in flight, whether the rerun was refused) and the verdict:
every file of ``hdlane digest`` equal to the uninterrupted run's, no temporary sibling (``.*.tmp``)
left anywhere under ``results/``, no rerun refused. Exit status 0 only if all three hold.
Defaults: the smoke config and one painted row scored on one target (every stage, ~30 jobs).
"""

from __future__ import annotations

import argparse
import base64
import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from hdlane.core.digest import compare_digests, output_digests

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_TARGET = "results/evaluation/ours-source-s0/culane.json"


@dataclass
class Kill:
    delay_s: float
    in_flight: list[str]
    landed: bool  # False: the run finished before the delay was up


@dataclass
class Outcome:
    kills: list[Kill] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)  # a rerun that failed, with its console tail
    differ: dict[str, list[str]] = field(default_factory=dict)
    leftovers: list[str] = field(default_factory=list)
    reference_s: float = 0.0
    startup_s: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.refused and not any(self.differ.values()) and not self.leftovers


def _command(workdir: Path, args: list[str]) -> list[str]:
    return [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "--directory", str(workdir),
            "--cores", "2", "--rerun-incomplete", *args]


def _in_flight(workdir: Path) -> list[str]:
    """The outputs Snakemake had marked incomplete when the kill landed: one marker file per
    output under .snakemake/incomplete/, named by the output path in URL-safe base64 (a long name
    split into folders, each but the last prefixed with '@')."""
    markers = workdir / ".snakemake" / "incomplete"
    names = []
    for marker in sorted(markers.rglob("*")) if markers.is_dir() else []:
        if marker.is_file():
            encoded = "".join(part.lstrip("@") for part in marker.relative_to(markers).parts)
            try:
                names.append(base64.urlsafe_b64decode(encoded.encode()).decode())
            except ValueError:
                names.append(encoded)
    return names


def _leftovers(results: Path) -> list[str]:
    return sorted(str(p.relative_to(results)) for p in results.rglob(".*.tmp"))


def run_with_kills(workdir: str | Path, args: list[str], kills: int, seed: int) -> Outcome:
    workdir = Path(workdir)
    reference, killed = workdir / "reference", workdir / "killed"
    for d in (reference, killed):
        d.mkdir(parents=True, exist_ok=True)
    out = Outcome()
    start = time.monotonic()
    subprocess.run(_command(reference, args), check=True, capture_output=True)
    out.reference_s = time.monotonic() - start
    # What a restart costs before any job runs (parsing the workflow, building the DAG): a dry run
    # of the finished reference. Each kill lands that long plus a random share of the run's own
    # time after its start, so the N kills spread over the whole run instead of piling up at the
    # start, where restarts alone would eat short delays.
    start = time.monotonic()
    subprocess.run(_command(reference, ["-n", *args]), check=True, capture_output=True)
    out.startup_s = time.monotonic() - start
    work_s = max(out.reference_s - out.startup_s, 1.0)
    rng = random.Random(seed)
    while sum(k.landed for k in out.kills) < kills:
        delay = out.startup_s + rng.uniform(0.5, 1.5) * work_s / kills
        proc = subprocess.Popen(_command(killed, args), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                start_new_session=True)  # its own process group: the kill takes every job
        try:
            _, err = proc.communicate(timeout=delay)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            out.kills.append(Kill(delay, _in_flight(killed), True))
            # A hard kill leaves Snakemake's lock behind, as after a power loss: unlock, as the README says.
            subprocess.run(_command(killed, ["--unlock", *args]), check=True, capture_output=True)
            continue
        out.kills.append(Kill(delay, [], False))
        if proc.returncode != 0:
            out.refused.append(err.decode(errors="replace")[-2000:])
        break  # finished before the kill: what is left is the final run below
    final = subprocess.run(_command(killed, args), capture_output=True, text=True)
    if final.returncode != 0:
        out.refused.append(final.stderr[-2000:])
    out.differ = compare_digests(output_digests(reference / "results"), output_digests(killed / "results"))
    out.leftovers = _leftovers(killed / "results")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("workdir", help="an empty folder: reference/ and killed/ are made in it")
    parser.add_argument("--target", nargs="+", default=[DEFAULT_TARGET])
    parser.add_argument("--configfile", nargs="+", default=[str(ROOT / "config" / "smoke.yaml")])
    parser.add_argument("--kills", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    a = parser.parse_args(argv)
    out = run_with_kills(a.workdir, [*a.target, "--configfile", *a.configfile], a.kills, a.seed)
    print(f"uninterrupted run: {out.reference_s:.0f} s (of it {out.startup_s:.0f} s before the first job)")
    print("| kill | delay (s) | outputs in flight |")
    print("|---|---|---|")
    for i, k in enumerate(out.kills, 1):
        what = ", ".join(k.in_flight) if k.in_flight else ("none" if k.landed else "(finished before the kill)")
        print(f"| {i} | {k.delay_s:.1f} | {what} |")
    landed = sum(k.landed for k in out.kills)
    differ = sum(len(v) for v in out.differ.values())
    print(f"\nkills survived / tried: {landed if out.ok else 0} / {landed}; files differing from the uninterrupted "
          f"run: {differ}; temporary files left: {len(out.leftovers)}; reruns refused: {len(out.refused)}")
    for kind, paths in out.differ.items():
        for path in paths:
            print(f"  {kind}: {path}")
    for path in out.leftovers:
        print(f"  left: {path}")
    for tail in out.refused:
        print(f"  refused:\n{tail}")
    return 0 if out.ok else 1


if __name__ == "__main__":
    sys.exit(main())
