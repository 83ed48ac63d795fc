import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.detector.train import train_detector
from hdlane.world.horizon import read_crop

adapt_crop = snakemake.input.get("adapt_crop")
train_detector(snakemake.input.manifest, snakemake.params.cfg, snakemake.params.seed, snakemake.output.model,
               snakemake.params.checkpoints, snakemake.input.val, snakemake.params.post,
               read_crop(snakemake.input.crop),
               out_log=snakemake.output.summary, threads=snakemake.threads,
               loader_workers=snakemake.params.loader_workers, image_cache_gb=snakemake.params.image_cache_gb,
               adapt_manifest=snakemake.input.get("adapt"), adapt_cut_top=read_crop(adapt_crop) if adapt_crop else None)
