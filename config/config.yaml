# hdlane default configuration: the embedded synthetic world, sized for a 2-core laptop.
# Every key is documented (with its default) in workflow/schemas/config.schema.yaml;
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

masks:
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

report:
  curvature_bins: 30
