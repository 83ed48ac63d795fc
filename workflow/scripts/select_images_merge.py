import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.surroundings.diversity import merge_selected

print(f"{merge_selected(list(snakemake.input.parts), snakemake.output.manifest)} rows")
