import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.core.io import write_json
from hdlane.report.lane_statistics import lane_statistics, plot_lane_statistics

plot_lane_statistics(snakemake.input.lanes, snakemake.input.frames, snakemake.output.plot,
                     title=f"{snakemake.wildcards.domain} masks", curvature_bins=snakemake.params.bins)
write_json(snakemake.output.stats, lane_statistics(snakemake.input.lanes, snakemake.input.frames))
