import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.detector.infer import predict_target
from hdlane.world.horizon import read_crop

predict_target(snakemake.params.kind, snakemake.input.model, snakemake.input.target, snakemake.output.predictions,
               snakemake.params.post, read_crop(snakemake.input.crop), threads=snakemake.threads,
               device=snakemake.params.device)
