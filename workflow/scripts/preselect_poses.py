import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.world.preselection import preselect_poses

p, s = snakemake.params.preselection, snakemake.params.structure
print(preselect_poses(snakemake.input.tiles, snakemake.input.poses, snakemake.input.camera, snakemake.params.drawing,
                      p["n_frames"], p["method"], p["duplicate_distance"], s["rank"], s["center"],
                      s["min_visible_fraction"], s["kappa"], s["seed"], snakemake.threads, snakemake.output.poses,
                      snakemake.output.summary))
