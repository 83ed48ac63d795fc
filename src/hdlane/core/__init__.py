"""The ground floor every stage stands on, knowing nothing of any stage:

- :mod:`.errors` — one exception type for bad input, naming the file or key and the problem
- :mod:`.checks` — argument checks shared by the library and the command line
- :mod:`.io` — atomic, deterministic writing and checked reading of every file kind
- :mod:`.ids` — identifiers that end up in file names
- :mod:`.registry` — models by config name, the torch device and precision a config names, Adam
- :mod:`.model_files` — the one rule for reading and writing model files
- :mod:`.resumable` — resumable training for every trainer
- :mod:`.preemption` — stopping cleanly on a scheduler's SIGTERM
- :mod:`.digest` — digests of a run's outputs, to show two runs agree
"""
