import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.datasets.tusimple_official import convert_official_root

labels = snakemake.params.labels
counts = convert_official_root(snakemake.params.root, snakemake.output.root, labels["train"], labels["val"],
                               labels["test"])
print(f"{snakemake.wildcards.domain}: {counts} frames converted from {snakemake.params.root}")
