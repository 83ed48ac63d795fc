import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.structure.eigenlanes import build_eigenlanes

print(build_eigenlanes(snakemake.input.lanes, snakemake.output.eigenlanes, snakemake.params.rank,
                       snakemake.params.center, snakemake.params.min_visible_fraction))
