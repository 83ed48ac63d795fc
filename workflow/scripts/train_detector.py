import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.detector.train import train_detector

train_detector(snakemake.input.manifest, snakemake.params.cfg, snakemake.params.seed, snakemake.output.model,
               snakemake.params.checkpoints, snakemake.input.val, snakemake.params.post,
               out_log=snakemake.output.summary, threads=snakemake.threads,
               adapt_manifest=snakemake.input.get("adapt"))
