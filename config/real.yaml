# The paper's experiments on the real CULane and TuSimple datasets, for a GPU box. Set the two
# dataset roots just below, then run it on top of config/config.yaml and the paper's sizes:
#   snakemake --cores N results/metrics.json --configfile config/gpu.yaml config/real.yaml
# (--configfile config/paper.yaml config/gpu.yaml config/real.yaml adds three seeds per row and the
# ablations). The README's "Using real data" walks through it: what each root must hold, and the
# disk, memory and time a run takes.
#
# Table III as the paper ran it: TuSimple's train split is the source (its photos train the
# generators, its labels are the scenes), CULane's test set with its nine categories scores it.
# Tables I / II: the HD-map source `source` -- your map and drive (the commented block below), or,
# until you set it, the embedded synthetic world -- scored on both real test sets.

domains:
  culane:
    kind: culane
    benchmark:
      root: /data/CULane     # <- CULane as downloaded: list/, driver_*_30frame/, laneseg_label_w16/
  tusimple:
    kind: tusimple
    benchmark:
      root: /data/TuSimple   # <- train_set.zip and test_set.zip unpacked here (clips/ merged), test_label.json beside
      layout: official       # the download as it is; rule tusimple_conversion writes its seg labels and lists
      tusimple_labels:       # SCNN's and lanedet's split: 3,268 frames train, 358 validate
        train: [label_data_0313.json, label_data_0601.json]
        val: [label_data_0531.json]
        test: test_label.json
  tusimple_train:            # Table III's source: the frames of TuSimple's train split and nothing else
    kind: source
    from_benchmark: tusimple
  source:                    # Tables I / II: your mapping drive (README "Using real data"); until then the embedded world
    # map: {kind: lanelet2, path: /data/drive/map.osm, origin: [37.40, 127.10, 0.0]}   # or opendrive, tiles
    # poses: {kind: table, path: /data/drive/poses.parquet}
    # camera: {kind: file, path: /data/drive/calib.yaml}
    # photos: {kind: folder, path: /data/drive/images, pattern: "{frame_id}.jpg"}
    poses:
      n_frames: 3600         # the embedded world's drive: about the TuSimple train split's size (ignored for a pose table)

# Sizes of the real data (config/gpu.yaml sets the networks' and images' sizes)
source_preselection:
  n_frames: null             # your drive: 7184 keeps the paper's LabsLane count of its least similar frames
structure:
  K_scene: 650               # 20 % of TuSimple's 3,268 train frames: K_scene x K_image = 3,250 painted images, as
                             # many as the photos source_only trains on (the default's rule)
  distances: table           # 3,268^2 x 4 B = 43 MB (a 7,184-frame drive: 206 MB); beyond ~20k masks: on_demand
detector:
  steps: 20000               # 20k steps of 8: 1.8 epochs of CULane's 88,880 train frames, 49 of TuSimple's 3,268
  batch_size: 8
  warmup_steps: 500
  val_every: 2000            # CULane's val_gt.txt is 9,675 frames: a validation is a sizeable share of a run
  image_cache_gb: 12         # CULane's train split is 52 GB decoded at 768 x 192: read per batch (SLURM profile: 16 GB a job)
  loader_workers: 8          # ... by 8 processes ahead of the GPU step

detectors: [erfnet, ganet_small]   # both families in Tables I and II; Table III: ERFNet alone, as the paper's table

generator_variants:          # Table III's SIS models as the paper trains them (config/gpu.yaml: their sizes)
  pix2pixhd: {name: pix2pixhd, lambda_reconstruction: 0.0, lambda_diversity: 0.0}
  oasis: {name: oasis, lambda_reconstruction: 0.0, lambda_diversity: 0.0}

experiments:
  # Tables I / II from the HD-map source: config/config.yaml's source_only, target_only, random, ours and
  # the controls run as they are (both detectors). Table III:
  table3_source_only: {train: source, source: tusimple_train, detectors: [erfnet]}
  table3_pix2pix: {train: synthetic, source: tusimple_train, scenes: random, images: random, generator: pix2pixhd,
                   detectors: [erfnet]}
  table3_oasis: {train: synthetic, source: tusimple_train, scenes: random, images: random, generator: oasis,
                 detectors: [erfnet]}
  table3_oasis_selection: {train: synthetic, source: tusimple_train, scenes: diverse, images: diverse,
                           generator: oasis, detectors: [erfnet]}
