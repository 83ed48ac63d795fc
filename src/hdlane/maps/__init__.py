"""HD maps: the canonical tile format every stage reads, and what becomes it.

- :mod:`.tiles` — the tile format (GeoParquet of 3D polylines in one local ENU frame)
- :mod:`.synthetic` — the embedded synthetic world, a seeded procedural road network
- :mod:`.lanelet2` — Lanelet2 OSM maps
- :mod:`.opendrive` — OpenDRIVE roads
- :mod:`.markings` — what a marking record says about its paint (lines, dashes, attribute class)
"""
