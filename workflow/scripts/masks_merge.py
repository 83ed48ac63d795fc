import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.masks.from_map import merge_chunks

merge_chunks(list(snakemake.input.chunks), snakemake.output.lanes, snakemake.output.frames)
