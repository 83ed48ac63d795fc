# hdlane: HD map -> lane masks -> diverse core set -> GAN surroundings -> lane detector -> metrics.
# This file only includes the stage rule files; all helpers live in workflow/rules/common.smk.
from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


include: "workflow/rules/common.smk"


wildcard_constraints:
    domain="|".join(DOMAINS),
    chunk=r"\d+",


include: "workflow/rules/world.smk"
include: "workflow/rules/masks.smk"
include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        "results/metrics.json",
