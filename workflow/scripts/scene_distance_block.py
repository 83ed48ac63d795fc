import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.structure.distance import write_distance_block

print(write_distance_block(snakemake.input.eigenlanes, snakemake.input.frames, snakemake.params.kappa,
                           snakemake.params.n_blocks, int(snakemake.wildcards.block), snakemake.output.block,
                           seed=snakemake.params.seed))
