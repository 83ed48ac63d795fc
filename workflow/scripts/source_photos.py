import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.photos import assemble_source

assemble_source(snakemake.input.plan, list(snakemake.input.chunks), snakemake.input.frames, snakemake.output.index)
