import sys

sys.stderr = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.report.metrics_file import write_run_metrics

write_run_metrics(snakemake.output.metrics, snakemake.output.tables, snakemake.output.fig4,
                  domains=snakemake.params.domains, statistics_files=snakemake.input.stats,
                  gap_file=snakemake.input.gap, selection_files=snakemake.input.selection,
                  session_files=snakemake.input.sessions, scene_files=snakemake.input.scenes,
                  paintings=snakemake.params.paintings, generator_summaries=snakemake.input.generator,
                  surroundings_files=snakemake.input.surroundings, runs=snakemake.params.runs,
                  evaluation_files=snakemake.input.evaluations,
                  train_logs=dict(zip(snakemake.params.run_ids, snakemake.input.train_logs)),
                  selection_ablation=snakemake.params.selection_ablation, fig4=snakemake.params.fig4,
                  table3=snakemake.params.table3, seed=snakemake.params.seed,
                  config_hash=snakemake.params.config_hash)
