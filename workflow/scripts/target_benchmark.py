import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.photos.domain import assemble_target

counts = assemble_target(snakemake.params.kind, snakemake.input.plan, list(snakemake.input.chunks),
                         snakemake.input.camera, snakemake.input.tiles, snakemake.input.poses,
                         snakemake.params.mask_spec, snakemake.output.root)
print(f"{snakemake.wildcards.domain}: {counts}")
