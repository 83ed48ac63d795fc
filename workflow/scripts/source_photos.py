import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.photos.domain import index_source_photos

index_source_photos(snakemake.params.photos, snakemake.input.plan, snakemake.input.frames, snakemake.input.camera,
                    snakemake.output.index, chunk_dirs=list(getattr(snakemake.input, "chunks", [])),
                    calibration=snakemake.params.calibration)
