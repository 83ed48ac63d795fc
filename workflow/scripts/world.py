import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.world.build import build_world

counts = build_world(snakemake.params.domain, snakemake.params.tile_size_m, snakemake.output.tiles,
                     snakemake.output.poses, snakemake.output.camera,
                     frame_prefix=snakemake.params.domain["frame_prefix"])
print(f"world {snakemake.wildcards.domain}: {counts}", file=sys.stderr)
