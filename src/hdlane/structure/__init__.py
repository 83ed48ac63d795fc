"""The structure stage: lane-structure diversity.

- :mod:`.eigenlanes` — lanes as vectors and their SVD basis (Eigenlanes)
- :mod:`.distance` — the scene distance of eq. 5 and its table, written in row blocks
- :mod:`.scene_set` — the diverse scene set (Algorithm 1), its report and share of the source
"""
