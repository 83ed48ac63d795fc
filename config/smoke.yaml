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
  culane:
    poses:
      n_frames: 80
    road:
      n_roads: 3
      road_length_m: 500.0
    benchmark:
      n_test: 18
      n_val: 4
      n_train: 6
  tusimple:
    poses:
      n_frames: 40
    road:
      n_roads: 2
      road_length_m: 700.0
    benchmark:
      n_test: 6
      n_val: 2
      n_train: 4
masks:
  n_chunks: 2
  width: 192
  height: 64
  line_width_px: 2
structure:
  K_scene: 8
detector:
  epochs: 1
  input_width: 192
  input_height: 64
  width: 0.25
experiments:
  source_only: {epochs: 1}
  target_only: {epochs: 1}
