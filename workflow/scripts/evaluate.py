import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.metrics.evaluate import evaluate_target
from hdlane.core.io import write_json

write_json(snakemake.output.result, evaluate_target(snakemake.params.kind, snakemake.input.target,
                                                    snakemake.input.predictions))
