import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.generator.train import train_generator

train_generator(snakemake.input.photos, snakemake.params.cfg, snakemake.params.seed, snakemake.output.model,
                snakemake.params.checkpoints, out_log=snakemake.output.summary,
                out_samples=snakemake.output.samples, threads=snakemake.threads,
                holdout=snakemake.params.holdout, feature_detector=snakemake.input.get("feature_detector"))
