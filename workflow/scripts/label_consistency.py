import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.surroundings.label_consistency import label_consistency
from hdlane.world.horizon import read_crop

stats = label_consistency(snakemake.input.model, snakemake.input.val, snakemake.input.scenes,
                          list(snakemake.input.candidates), snakemake.input.frames, snakemake.output.stats,
                          snakemake.params.post, snakemake.params.candidates_per_scene,
                          read_crop(snakemake.input.crop),
                          detector_run=snakemake.params.run, threads=snakemake.threads,
                          device=snakemake.params.device, out_png=snakemake.output.sheet)
print(f"F1 painted {stats['painted']['f1']}, source photos {stats['source_photos']['f1']}, "
      f"ratio {stats['f1_ratio']}")  # the ratio is None when the detector reads nothing on the photos
