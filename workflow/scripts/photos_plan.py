import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.photos.domain import plan_photos

counts = plan_photos(snakemake.params.domain, snakemake.input.tiles, snakemake.input.poses, snakemake.input.camera,
                     snakemake.output.plan, snakemake.params.mask_spec)
print(f"plan {snakemake.wildcards.domain}: {counts}")
