"""The report stage: what a run produced and how its detectors scored, as numbers, tables and
pictures.

- :mod:`.lane_statistics` — a mask set's lane statistics (the paper's Fig. 2a)
- :mod:`.sheets` — contact sheets of each domain's photos, the source drive's session sheet
- :mod:`.domain_gap` — the gap between source and targets before any detector is trained
- :mod:`.error_analysis` — one run on one target: where its lanes go wrong, drawn
- :mod:`.comparisons` — per-experiment results, paired-bootstrap comparisons, painting → photo transfer
- :mod:`.tables` — ``results/report/tables.md`` and the claims paragraph
- :mod:`.metrics_file` — ``results/metrics.json``
- :mod:`.timing` — where a run's time went (``time_table.md``)
- :mod:`.painting_gap` — a study: painted against photographed training sets of the same masks
- :mod:`.figures` — matplotlib without a display, PNGs written whole
"""
