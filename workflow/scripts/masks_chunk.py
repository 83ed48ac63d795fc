import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.masks.from_map import masks_for_chunk

frames, lanes = masks_for_chunk(snakemake.input.tiles, snakemake.input.poses, snakemake.input.camera,
                                snakemake.params.spec, snakemake.params.n_chunks, int(snakemake.wildcards.chunk),
                                snakemake.output.chunk)
print(f"chunk {snakemake.wildcards.chunk}: {frames} frames, {lanes} lanes")
