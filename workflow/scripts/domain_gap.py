import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.report.domain_gap import domain_gap

domain_gap(snakemake.params.domains, snakemake.params.kinds, list(snakemake.input.plans),
           list(snakemake.input.source_index), list(snakemake.input.targets), list(snakemake.input.cameras),
           list(snakemake.input.lanes), list(snakemake.input.frames), snakemake.output.plot, snakemake.output.stats)
