import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.structure.scene_set import select_scenes

print(select_scenes(list(snakemake.input.get("blocks", [])), snakemake.params.k, snakemake.params.method,
                    snakemake.params.seed, snakemake.output.manifest, snakemake.output.csv, snakemake.params.parameters,
                    eigenlanes_path=snakemake.input.get("eigenlanes"), frames_path=snakemake.input.get("scene_frames"),
                    kappa=snakemake.params.kappa, workers=snakemake.threads, all_frames_path=snakemake.input.all_frames,
                    holdout=snakemake.params.holdout))
