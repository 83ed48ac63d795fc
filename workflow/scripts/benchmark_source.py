import os
import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.masks.from_benchmark import convert_train_split

n_frames, n_lanes = convert_train_split(snakemake.params.kind, snakemake.input.root, snakemake.params.spec,
                                        os.path.dirname(snakemake.output.frames),
                                        os.path.dirname(snakemake.output.photos))
print(f"{n_frames} frames, {n_lanes} lanes from the train split of {snakemake.input.root}", file=sys.stderr)
