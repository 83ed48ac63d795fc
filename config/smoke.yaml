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
  attributes: true
  n_chunks: 2
  width: 192
  height: 64
  line_width_px: 2
structure:
  K_scene: 8
detector:
  steps: 4
  val_every: 2
  input_width: 192
  input_height: 64      # a multiple of 32 for ganet_small
  width: 0.25
  ganet: {neck_channels: 16, lfa_points: 5}
generator:
  width: 96
  height: 32
  channels: 2
  n_blocks: 3
  z_dim: 4
  spade_hidden: 4
  d_channels: [4, 8, 8]
  batch_size: 2
  iterations: 3
  bn_refresh_batches: 2
  sample_every: 2
  checkpoint_every: 2
  threads: 1
generator_variants:
  attributes: {condition: lanes_attributes}
surroundings:
  n_candidates: 4
  K_image: 3
detectors: [erfnet, ganet_small]   # both families in Tables I and II (the ablations: erfnet only)
experiments:
  random: {train: synthetic, scenes: random, images: random, seeds: [0, 1], detectors: [erfnet]}
  ours: {train: synthetic, scenes: diverse, images: diverse, seeds: [0, 1]}
  ours_attributes: {train: synthetic, scenes: diverse, images: diverse, generator: attributes, seeds: [0],
                    detectors: [erfnet]}
  photos_of_scenes: {train: scene_photos, scenes: diverse, seeds: [0], detectors: [erfnet]}
  ours_plus_photos: {train: synthetic, scenes: diverse, images: diverse, with_source_photos: true, seeds: [0],
                     detectors: [erfnet]}
  source_augmented: {train: source, augment: [photometric, randconv], seeds: [0], detectors: [erfnet]}
  max_squares: {train: source, adapt: max_squares, seeds: [0], detectors: [erfnet]}
  fig4_random10: {train: synthetic, scenes: diverse, images: random, K_image: 4, seeds: [0], detectors: [erfnet]}
  fig4_diverse2: {train: synthetic, scenes: diverse, images: diverse, K_image: 2, seeds: [0], detectors: [erfnet]}
  fig4_diverse10: {train: synthetic, scenes: diverse, images: diverse, K_image: 4, seeds: [0], detectors: [erfnet]}
