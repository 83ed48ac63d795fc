"""The photos stage: what each domain's images are.

- :mod:`.domain` — a domain's photo plan (styles, sessions), the source photo index, the target
  benchmarks' CULane / TuSimple layouts, and a user's own photos
- :mod:`.render` — the procedural renderer: map tile + pose + camera + style -> a road scene
"""
