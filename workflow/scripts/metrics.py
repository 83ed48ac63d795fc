import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.results import write_report
from hdlane.structure import scene_set_share
from hdlane.experiments import painting_parts
from hdlane.io import read_json
from hdlane.report import run_metadata, write_metrics

statistics = {d: read_json(p) for d, p in zip(snakemake.params.domains, snakemake.input.stats)}
statistics["domain_gap"] = read_json(snakemake.input.gap)
for d, p in zip(snakemake.params.domains, snakemake.input.selection):
    statistics[d]["selection"] = read_json(p)["objective"]
for d, p in zip(snakemake.params.domains, snakemake.input.sessions):
    statistics[d]["sessions"] = read_json(p)
for d, p in zip(snakemake.params.domains, snakemake.input.scenes):
    statistics[d]["scene_set"] = scene_set_share(p)
surroundings = {}
for p, g, s in zip(snakemake.params.paintings, snakemake.input.generator, snakemake.input.surroundings):
    summary = read_json(g)
    surroundings[p] = read_json(s)
    # a benchmark source has no lane statistics of its own: its entry holds its generators only
    statistics.setdefault(painting_parts(p)[0], {}).setdefault("generators", {})[p] = {
        "iterations": summary["iterations"], "history": summary["history"][-1:], "quality": surroundings[p]}
logs = dict(zip(snakemake.params.run_ids, snakemake.input.train_logs))
experiments, stated, transfer = write_report(snakemake.params.runs, list(snakemake.input.evaluations), logs,
                                   snakemake.output.tables, snakemake.params.selection_ablation,
                                   snakemake.params.fig4, snakemake.output.fig4, seed=snakemake.params.seed,
                                   surroundings=surroundings, table3=snakemake.params.table3,
                                   scene_sets={d: statistics[d]["scene_set"] for d in snakemake.params.domains})
write_metrics(snakemake.output.metrics, statistics, experiments=experiments, comparisons=stated, transfer=transfer,
              metadata=run_metadata(snakemake.params.config_hash, snakemake.params.seed))
