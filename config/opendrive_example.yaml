# The source domain read from an OpenDRIVE road: esmini's e6mini.xodr (1.5 km of paramPoly3
# curves, 3 + 3 driving lanes, broken 6/12 m lane lines, solid edges; MPL-2.0, see
# data/maps/opendrive/LICENSE.md), poses sampled along its driving lanes. Run the whole chain with:
#   snakemake --cores 2 results/metrics.json --configfile config/opendrive_example.yaml
domains:
  source:
    seed: 1
    frame_prefix: xodr
    map:
      kind: opendrive
      path: data/maps/opendrive/e6mini.xodr
    poses:
      kind: synthetic
      n_frames: 600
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
