import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.core.io import write_json
from hdlane.report.sheets import session_sheet

summary = session_sheet(snakemake.input.photos, snakemake.input.frames, snakemake.input.lanes, snakemake.output.plot,
                        title=f"{snakemake.wildcards.domain}: the drive by session")
write_json(snakemake.output.summary, {str(k): v for k, v in summary.items()})
