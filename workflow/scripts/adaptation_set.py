import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.detector.sets import build_adaptation_set

n = build_adaptation_set(snakemake.params.kind, snakemake.input.root, snakemake.output.manifest)
print(f"{n} unlabelled target images")
