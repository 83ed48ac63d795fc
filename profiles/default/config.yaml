# Local runs. Snakemake picks this workflow profile up by itself (profiles/default).
# Per-rule threads and memory live in the rules; override them here or with --set-resources.
rerun-incomplete: true    # redo jobs a killed run left incomplete instead of stopping
printshellcmds: true
show-failed-logs: true    # the failed job's log (its one-line reason) on the console, not only "check log file(s)"
