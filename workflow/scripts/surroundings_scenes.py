import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.surroundings.diversity import scene_table

n = scene_table(snakemake.input.diverse, snakemake.input.random, snakemake.input.photos, snakemake.params.n_chunks,
                snakemake.output.scenes)
print(f"{n} scenes to paint")
