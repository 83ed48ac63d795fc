import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.generator.synthesize import synthesize_chunk

n = synthesize_chunk(snakemake.input.model, snakemake.input.scenes, int(snakemake.wildcards.chunk),
                     snakemake.params.n_candidates, snakemake.params.seed, snakemake.output.images,
                     threads=snakemake.threads, device=snakemake.params.device)
print(f"{n} images")
