import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.photos import assemble_source

assemble_source(snakemake.input.plan, list(snakemake.input.chunks), snakemake.input.frames, snakemake.output.index)
