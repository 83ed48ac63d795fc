"""What the paintings lack: a painted training set against the photos of the same masks, on a
finished run's own files (``hdlane.report.painting_gap``).

    python benchmarks/painting_gap.py RUN_DIR [--painted ours-source-s0] [--photos photos_of_scenes-source-s0]
        [--per-frame 5] [--domain source] [--out benchmarks/out/painting_gap]

RUN_DIR holds a finished default run's ``results/``. The two runs' training manifests
(``results/detector/<run>/train.parquet``) give the images and the mask each shows; their
``results/evaluation/<run>/culane.json`` and ``results/report/errors/<run>/culane.json``, where
present, say how each detector reads the CULane-like target. Prints one table of image measures
(ground below the horizon cut: marking contrast and width, paint coverage per lane slot, spectral shares,
lighting spread) and one of the detectors' CULane-like F1 by category and recall by slot; writes
``OUT/painting_gap.json`` and ``OUT/painting_gap.png`` (photo and paintings of a few masks, both
sets' mean log power spectra and their difference).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdlane.report.painting_gap import painting_gap  # noqa: E402
from hdlane.world.horizon import read_crop  # noqa: E402


def _eval(results: Path, run: str) -> dict | None:
    evaluation = results / "evaluation" / run / "culane.json"
    errors = results / "report" / "errors" / run / "culane.json"
    if not evaluation.exists():
        return None
    # The error analysis is not an input of the evaluation: in a folder where only the evaluation
    # was asked for again (a budget point) it may be the older predictions'. Skip it then.
    if not errors.exists():
        errors = None
    elif errors.stat().st_mtime < (results / "predictions" / run / "culane").stat().st_mtime:
        print(f"{errors} is older than {run}'s predictions: not read (ask Snakemake for it to refresh it)")
        errors = None
    return {"evaluation": evaluation, "errors": errors}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--painted", default="ours-source-s0")
    parser.add_argument("--photos", default="photos_of_scenes-source-s0")
    parser.add_argument("--per-frame", type=int, default=5, help="images of each mask measured per set")
    parser.add_argument("--domain", default="source", help="the domain both sets show (its crop.json gives the cut)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks/out/painting_gap")
    args = parser.parse_args()
    results = args.run_dir / "results"
    args.out.mkdir(parents=True, exist_ok=True)
    out = painting_gap(results / "detector" / args.painted / "train.parquet",
                       results / "detector" / args.photos / "train.parquet",
                       read_crop(results / "world" / args.domain / "crop.json"),
                       args.out / "painting_gap.json", args.out / "painting_gap.png", per_frame=args.per_frame,
                       painted_eval=_eval(results, args.painted), photo_eval=_eval(results, args.photos))
    sets = out["sets"]
    fmt = lambda v, spec=".3f": "-" if v is None else format(v, spec)  # noqa: E731
    print(f"\n{out['shared_masks']} masks in both sets ({args.painted} painted, {args.photos} photographed)\n")
    print("| set | images | marking contrast (grey levels) | marking width (px) | paint coverage slot 1/2/3/4 | "
          "spectral share: horizontal axis / vertical axis / > 0.25 cyc/px | mean luminance (spread across images) |")
    print("|---|---|---|---|---|---|---|")
    for name in ("photos", "painted"):
        s = sets[name]
        cov = " / ".join(fmt(s["paint_coverage_per_slot"][k], ".2f") for k in ("1", "2", "3", "4"))
        print(f"| {name} | {s['images']} | {s['lane_contrast']:.1f} | {s['marking_width_px']:.1f} | {cov} | "
              f"{s['spectral_horizontal_axis_share']:.3f} / {s['spectral_vertical_axis_share']:.3f} / "
              f"{s['spectral_high_frequency_share']:.4f} | {s['luminance_mean']:.0f} ({s['luminance_spread_across_images']:.1f}) |")
    detectors = out.get("detectors")
    if detectors and all(detectors.values()):
        cats = sorted(detectors["photos"]["category_f1"])
        print("\n| detector trained on | CULane-like F1 | " + " | ".join(cats) + " | recall slot 1/2/3/4 | "
              "frames with fewer lanes than GT |")
        print("|---|---|" + "---|" * len(cats) + "---|---|")
        for name in ("photos", "painted"):
            d = detectors[name]
            rec = d.get("recall_per_slot") or {}
            print(f"| {name} | {100 * d['f1']:.1f} | " + " | ".join(f"{100 * d['category_f1'][c]:.1f}" for c in cats)
                  + " | " + " / ".join(fmt(rec.get(k), ".2f") for k in ("1", "2", "3", "4"))
                  + f" | {d.get('frames_with_fewer_lanes_than_gt', '-')} of {d.get('frames', '-')} |")
    print(f"\nwrote {args.out / 'painting_gap.json'} and {out['figure']}")


if __name__ == "__main__":
    main()
