# hdlane default configuration: the embedded synthetic world, sized for a 2-core laptop.
# Every key is documented (with its default) in docs/configuration.md (generated from src/hdlane/schema/);
# keys left out take their defaults, unknown keys are an error.

seed: 0                 # global seed, recorded in results/metrics.json
tile_size_m: 200.0      # edge of a square HD-map tile (metres)

domains:
  # The source domain: the HD map, poses and camera the framework learns from
  # (the paper's LabsLane role). Point map/poses/camera at your own files to use real data.
  source:
    seed: 1
    frame_prefix: src
    map:
      kind: synthetic   # synthetic | lanelet2 (path: an .osm file) | tiles (path: a tile folder)
      path: null
      origin: null      # Lanelet2 only: [lat, lon, h] of the local frame; null = map centre
    road:               # road convention of the synthetic world (ignored for real maps)
      n_roads: 6
      road_length_m: 1200.0
      lanes_per_direction: [1, 4]
      lane_width_m: [2.7, 3.9]
      min_radius_m: 120.0
      max_grade: 0.06
      dash_length_m: 3.0
      gap_length_m: 6.0
    poses:
      kind: synthetic   # synthetic (sampled along drivable lanes) | table (path: Parquet/CSV)
      path: null
      n_frames: 600
      spacing_m: 8.0
    camera:
      kind: synthetic   # synthetic (below) | file (path: calibration YAML/JSON)
      path: null
      synthetic:
        width: 1920
        height: 640
        hfov_deg: 80.0
        height_m: 1.6
        pitch_deg: 3.0
    render:             # source photos, at the masks' training resolution
      supersample: 2
      n_chunks: 2
      sessions: 5       # the drive is 5 sessions along the route, each with its own look (docs/stages.md "Sessions")
      session_jitter: 0.1
      style:            # deliberately narrow: one city, daytime, one camera
        lighting: {day: 0.7, overcast: 0.3}
        asphalt: [85.0, 110.0]
        grounds: [grass, concrete]
        marking_fade: [0.0, 0.2]
        vehicles: [0, 2]
        shadow_probability: 0.2
        noise: [1.0, 3.0]
        blur_probability: 0.1

  # Unseen target benchmarks: other worlds, road conventions, cameras and lighting, written in the
  # real CULane and TuSimple layouts so evaluation follows the real datasets' path.
  culane:
    kind: culane
    seed: 101
    frame_prefix: cu
    road:               # urban and suburban roads, tighter curves, more varied paint
      n_roads: 8
      road_length_m: 900.0
      lanes_per_direction: [1, 4]
      lane_width_m: [3.0, 3.75]
      min_radius_m: 90.0
      dash_length_m: 4.0
      gap_length_m: 6.0
      center_line_styles: {yellow_solid_solid: 0.3, white_dashed: 0.3, yellow_dashed: 0.2, white_solid: 0.2}
      edge_line_probability: 0.6
      missing_marking_probability: 0.15
    poses:
      n_frames: 700
      spacing_m: 6.0
    camera:
      synthetic: {width: 1640, height: 590, hfov_deg: 70.0, height_m: 1.45, pitch_deg: 2.0}
    render:
      n_chunks: 2
      style:
        lighting: {day: 0.45, overcast: 0.25, dusk: 0.1, night: 0.2}
        asphalt: [60.0, 130.0]
        marking_fade: [0.0, 0.5]
        vehicles: [0, 6]
        shadow_probability: 0.3
        glare_probability: 0.05
        arrow_probability: 0.1
        noise: [2.0, 7.0]
        blur_probability: 0.3
    benchmark:
      n_test: 180
      n_val: 40
      n_train: 200
  tusimple:
    kind: tusimple
    seed: 202
    frame_prefix: ts
    road:               # highways: wide lanes, gentle curves, long sections
      n_roads: 6
      road_length_m: 1500.0
      lanes_per_direction: [2, 4]
      lane_width_m: [3.5, 3.8]
      min_radius_m: 600.0
      max_radius_m: 4000.0
      max_grade: 0.03
      dash_length_m: 3.05
      gap_length_m: 9.15
      one_way_probability: 0.5
      center_line_styles: {yellow_solid: 0.5, yellow_solid_solid: 0.5}
      edge_line_probability: 0.95
      missing_marking_probability: 0.05
      section_length_m: [400.0, 1000.0]
    poses:
      n_frames: 500
      spacing_m: 10.0
    camera:
      synthetic: {width: 1280, height: 720, hfov_deg: 60.0, height_m: 1.8, pitch_deg: 1.0, principal_row: 0.4}
    render:
      n_chunks: 2
      style:
        lighting: {day: 0.8, overcast: 0.2}
        asphalt: [80.0, 140.0]
        grounds: [dirt, grass]
        vehicles: [0, 4]
        noise: [1.0, 4.0]
    benchmark:
      n_test: 120
      n_val: 30
      n_train: 200

masks:
  attributes: true      # marking-attribute maps beside the masks, for generator_variants.attributes
  n_chunks: 2           # shards of frames (fixed count => the DAG is known before the run)
  width: 384            # training resolution of the masks (the paper: 768 x 256)
  height: 128
  line_width_px: 4
  lookahead_m: 12.0     # lanes are ranked by lateral offset this far ahead
  max_left: 2           # 2 + 2 slots: 1 = second left, 2 = ego left, 3 = ego right, 4 = second right
  max_right: 2
  max_range_m: 80.0
  n_rows: 50            # lanes.parquet samples each lane at this many fixed rows
  row_top: 0.3

structure:              # diverse core set of lane structures (eigenlanes + eq. 5 + Algorithm 1)
  rank: 4               # eigenlanes kept
  center: false         # Eigenlanes' SVD is uncentered
  kappa: auto           # missing-lane cost; auto = 95th percentile of lane distances of random mask pairs
  n_blocks: 2           # row blocks of the distance table
  distances: table      # table (stored, N^2 x 4 bytes) | on_demand (no table: for N far beyond ~20k masks)
  K_scene: 110          # masks selected: 20 % of the 540 training-split masks, so K_scene x K_image >= source_only's photos
  method: greedy_swap   # greedy | greedy_swap | literal | kcenter | random

source_preselection:    # thin a large source pose set to the least similar frames before rendering
  n_frames: null        # null = off (every pose is rendered); e.g. 7184 of a 100k-frame drive as in the paper
  method: kcenter       # kcenter (farthest-first, drops duplicates) | greedy (Algorithm 1)
  duplicate_distance: 0.05  # kcenter: frames closer than this to a kept one are duplicates

detector:               # ERFNet (background + 4 lane slots + existence head), CPU-sized
  name: erfnet
  width: 0.5            # channel multiplier; 1.0 = the paper's network
  input_width: 384      # the image below the horizon cut (domains.<d>.cut_top), resized; the paper: 768 x 256
  input_height: 96
  steps: 1000           # equal budget: optimizer steps of batch_size images for every experiment
  batch_size: 2         # half the default run's detector time for 0.5-4.9 F1 of the instrument (docs/benchmarks.md); paper.yaml: 4
  warmup_steps: 100
  optimizer: adam       # the reference SGD (lr 0.01) assumes ImageNet weights; from scratch Adam converges on CPU
  lr: 0.006
  val_every: 100        # checkpoint selection on the training domain's validation split
  precision: auto       # bf16 autocast where the CPU/GPU has native bf16, else fp32
  channels_last: true
  threads: 1
  blur: 3               # the reference 9 x 9 blur is for 976-px-wide maps

generator:              # lane labels -> photo. CPU default: pix2pixHD + the diversity-sensitive terms (docs/stages.md "generator"):
                        # at this budget OASIS paints lanes the detector barely reads (0.09-0.12 of its F1 on photos)
  name: pix2pixhd       # the paper's is oasis (generator_variants.oasis in config/table3.yaml and config/paper.yaml)
  width: 384            # the detector's input width and the masks' resolution
  height: 128
  occluders: false      # true: paint the source drive's vehicles too, each painting borrowing one photo's (docs/stages.md)
  channels: 8
  n_blocks: 4           # pix2pixhd: residual blocks at its bottleneck (oasis: SPADE blocks)
  n_downsample: 3       # pix2pixhd: a 48 x 16 bottleneck
  upsample: resize      # pix2pixhd: nearest 2x + conv, no checkerboard (transposed = the reference)
  z_dim: 16             # pix2pixhd: a 16-channel noise field on the bottleneck grid
  spade_hidden: 16      # oasis only
  d_channels: [16, 32, 32, 64]
  spectral_norm: []     # oasis only: OASIS normalizes both; without it the detector reads 0.36 of what it reads on photos, not 0.002
  adam_beta1: 0.5       # pix2pixHD's (OASIS 0)
  lr_g: 0.0004
  lr_d_factor: 4.0
  batch_size: 1         # pix2pixHD's own; at 384 x 128 one pair costs what four did at 192 x 64
  iterations: 1800      # pix2pixHD with both terms, batch 1, runs ~4.3 it/s on 2 threads here
  lambda_reconstruction: 10.0   # L1 of the mean of two paintings to the label's photo (Yang et al. 2019)
  lambda_diversity: 8.0         # their diversity-sensitive term: the noise must change the painting
  diversity_scale: 8            # ... judged on 8 x 8 cell means: a change of look, not of texture (docs/experiments.md)
  lambda_labelmix: 5.0  # oasis only
  sample_every: 600
  threads: 1           # one core, so the source and target detectors train beside it on 2 cores

generator_variants:     # more generators per source domain: the generator config with these keys changed
  attributes: {condition: lanes_attributes}   # slots + the map's marking attributes (beyond the paper)

surroundings:           # candidates per scene and their diverse core set (1 - MS-SSIM, Algorithm 1)
  n_candidates: 20      # the paper: 100
  n_chunks: 2
  K_image: 5
  method: greedy_swap

experiments:            # each trains through the same rule, with the same budget (detector.steps)
  source_only: {train: source, seeds: [0]}     # the source photos (minus the held-out validation frames)
  target_only: {train: target, seeds: [0]}     # each target's own train split: the upper bound
  # Painted images of K_scene scenes x K_image candidates (Tables I-III):
  random:      {train: synthetic, scenes: random,  images: random,  seeds: [0]}
  ours:        {train: synthetic, scenes: diverse, images: diverse, seeds: [0]}
  # Beyond the paper: the same scenes and image selection, painted by the attribute-conditioned generator
  ours_attributes: {train: synthetic, scenes: diverse, images: diverse, generator: attributes, seeds: [0]}
  # Controls that say where a gap to source_only comes from (README "Results"):
  photos_of_scenes: {train: scene_photos, scenes: diverse, seeds: [0]}   # ours' masks, photographed not painted
  ours_plus_photos: {train: synthetic, scenes: diverse, images: diverse, with_source_photos: true, seeds: [0]}
  source_augmented: {train: source, augment: [photometric, randconv], seeds: [0]}  # the single-source DG baseline
  # A reference row that sees each target's unlabelled train images (Table I's domain adaptation):
  max_squares: {train: source, adapt: max_squares, seeds: [0], detectors: [erfnet]}  # its loss needs slot probabilities
  # scenes_only / images_only, ADVENT's entropy, Fig. 4, Table III, GANet and 3 seeds: config/paper.yaml

report:
  curvature_bins: 30
