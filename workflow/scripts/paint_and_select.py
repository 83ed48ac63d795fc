import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.surroundings.selected_only import paint_and_select_chunk

p = snakemake.params
counts = paint_and_select_chunk(snakemake.input.model, snakemake.input.scenes, int(snakemake.wildcards.chunk),
                                p.n_candidates, p.seed, p.ks, p.method, p.seed, p.runs, p.keep_all_scenes,
                                snakemake.output.images, snakemake.output.similarity, list(snakemake.output.selected),
                                p.analysis_height, threads=snakemake.threads, device=p.device,
                                ms_ssim_device=p.ms_ssim_device)
print(counts)
