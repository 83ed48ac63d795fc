import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.surroundings.diversity import surroundings_report

print(surroundings_report(snakemake.input.scenes, list(snakemake.input.images), list(snakemake.input.similarity),
                          snakemake.input.photos, snakemake.output.grid, snakemake.output.stats,
                          label_consistency=snakemake.input.get("label_consistency"),
                          generator=snakemake.params.generator))
