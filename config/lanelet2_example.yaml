# The source domain read from the real Lanelet2 example map (Karlsruhe; BSD-3-Clause, FZI),
# poses sampled along its drivable lanelets. Run with:
#   snakemake --cores 2 results/metrics.json --configfile config/lanelet2_example.yaml
# (or the target "masks" for the masks alone)
domains:
  source:
    seed: 1
    frame_prefix: ll2
    map:
      kind: lanelet2
      path: data/maps/lanelet2/mapping_example.osm
      origin: null
    poses:
      kind: synthetic
      n_frames: 300
      spacing_m: 4.0
      min_lane_length_m: 5.0
    camera:
      kind: synthetic
      synthetic:
        width: 1640
        height: 590
        hfov_deg: 80.0
        height_m: 1.5
        pitch_deg: 4.0
