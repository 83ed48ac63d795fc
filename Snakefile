# hdlane: HD map -> lane masks -> diverse core set -> GAN surroundings -> lane detector -> metrics.
# This file only includes the stage rule files; all helpers live in workflow/rules/common.smk.
import os
import re

from snakemake.utils import min_version

min_version("9.0")


# The default config lives next to this file, so a run from another --directory still starts
# from it; --configfile files are merged on top (nested keys merge, they do not replace).
configfile: os.path.join(workflow.basedir, "config", "config.yaml")


include: "workflow/rules/common.smk"


wildcard_constraints:
    domain="|".join(DOMAINS),
    painting="|".join(re.escape(p) for p in PAINTINGS) or "none",
    chunk=r"\d+",
    block=r"\d+",
    k=r"\d+",
    run="|".join(RUN_BY_ID) or "none",
    target="|".join(TARGET_DOMAINS) or "none",


include: "workflow/rules/world.smk"
include: "workflow/rules/masks.smk"
include: "workflow/rules/photos.smk"
include: "workflow/rules/structure.smk"
include: "workflow/rules/generator.smk"
include: "workflow/rules/surroundings.smk"
include: "workflow/rules/detector.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/timing.smk"


rule all:
    default_target: True
    input:
        "results/metrics.json",
        "results/report/time_table.md",
