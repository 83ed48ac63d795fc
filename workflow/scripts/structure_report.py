import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.structure.scene_set import structure_report

structure_report(list(snakemake.input.get("blocks", [])), snakemake.input.manifest, snakemake.input.lanes,
                 snakemake.input.frames, snakemake.output.objective, snakemake.output.histograms, snakemake.output.grid,
                 snakemake.output.stats, eigenlanes_path=snakemake.input.get("eigenlanes"),
                 kappa=snakemake.params.kappa, seed=snakemake.params.seed)
