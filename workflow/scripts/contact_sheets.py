import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.report import contact_sheets

contact_sheets(snakemake.params.domains, snakemake.params.kinds, list(snakemake.input.plans),
               list(snakemake.input.source_index), list(snakemake.input.targets), snakemake.output.sheets)
