import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.surroundings.diversity import image_similarity_chunk

n = image_similarity_chunk(snakemake.input.images, snakemake.output.similarity, snakemake.params.analysis_height,
                           threads=snakemake.threads, device=snakemake.params.device)
print(f"{n} pairs")
