import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.report.sheets import contact_sheets

contact_sheets(snakemake.params.domains, snakemake.params.kinds, list(snakemake.input.plans),
               list(snakemake.input.source_index), list(snakemake.input.targets), snakemake.output.sheets)
