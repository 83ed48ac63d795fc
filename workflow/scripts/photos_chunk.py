import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.photos.domain import render_chunk

width, height = snakemake.params.size
n = render_chunk(snakemake.params.domain, snakemake.input.tiles, snakemake.input.poses, snakemake.input.camera,
                 snakemake.input.plan, snakemake.params.n_chunks, int(snakemake.wildcards.chunk), snakemake.output.chunk,
                 width=width, height=height)
print(f"rendered {n} frames")
