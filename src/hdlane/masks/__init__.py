"""The masks stage: lane label masks and the lanes they show.

- :mod:`.from_map` — masks of an HD map seen from the poses through the camera
- :mod:`.from_benchmark` — a target benchmark's train split as a source's masks and photos (Table III)
"""
