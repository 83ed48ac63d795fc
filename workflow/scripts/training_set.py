import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.detector.sets import build_training_sets

inputs = {k: (list(v) if k == "candidates" else v) for k, v in snakemake.input.items()}
counts = build_training_sets(snakemake.params.spec, inputs, snakemake.output.manifest, snakemake.output.val)
print(f"{counts['train']} training images, {counts['val']} validation frames")
