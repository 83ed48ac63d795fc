import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.world.horizon import write_crop

spec = snakemake.params.spec
crop = write_crop(snakemake.output.crop, spec["cut_top"], spec["kind"], snakemake.input.get("camera"),
                  spec["horizon_margin"])
print(f"cut_top {crop['cut_top']:.4f} ({crop['from']})")
