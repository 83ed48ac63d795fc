# A tiny configuration for the test suite: the whole chain in seconds.
# Used on top of config/config.yaml: snakemake --configfile config/smoke.yaml ...
domains:
  source:
    road:
      n_roads: 2
      road_length_m: 500.0
    poses:
      n_frames: 40
    camera:
      synthetic:
        width: 960
        height: 320
masks:
  n_chunks: 2
  width: 192
  height: 64
  line_width_px: 2
