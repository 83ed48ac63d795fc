import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.surroundings.diversity import select_images_chunk

n = select_images_chunk(snakemake.input.similarity, [int(snakemake.wildcards.k)], snakemake.params.method,
                        snakemake.params.seed, snakemake.output.selected)
print(f"{n} selected rows")
