import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from pathlib import Path

from hdlane.detector.infer import predict_culane, predict_tusimple
from hdlane.io import atomic_dir

root = snakemake.input.target
if snakemake.params.kind == "culane":
    predict_culane(snakemake.input.model, root, f"{root}/list/test.txt", snakemake.output.predictions,
                   snakemake.params.post, threads=snakemake.threads)
else:
    with atomic_dir(snakemake.output.predictions) as tmp:
        predict_tusimple(snakemake.input.model, root, f"{root}/test_label.json", Path(tmp) / "predictions.json",
                         snakemake.params.post, threads=snakemake.threads)
