import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.report.error_analysis import analyse_errors

analyse_errors(snakemake.params.kind, snakemake.input.target, snakemake.input.predictions, snakemake.output.summary,
               snakemake.output.plot, snakemake.output.sheet,
               title=f"{snakemake.wildcards.run} on {snakemake.wildcards.target}")
