# Table III as the paper ran it: a benchmark's images, not the HD map, as the source of the framework.
# Used on top of config/config.yaml (one --configfile with both files):
#   snakemake --cores 2 results/metrics.json --configfile config/config.yaml config/table3.yaml
# The TuSimple-like target's train split (its train_gt.txt images and seg labels) becomes the source
# domain `tusimple_train`: its photos train the generators, its lane labels are the scenes, its own
# held-out frames validate; the runs are scored on every other target (here the CULane-like one), never
# on tusimple. Every row trains with the same detector budget (detector.steps).
domains:
  source: {}                   # the HD-map source (config/config.yaml); kept so this file validates alone
  tusimple: {kind: tusimple}   # the benchmark (config/config.yaml renders it)
  tusimple_train:
    kind: source
    from_benchmark: tusimple
generator_variants:             # the paper's two SIS models as the paper trains them: no photo or diversity terms;
                                # 192 x 64, batch 4: the size the README's Table III was measured at
  pix2pixhd: {name: pix2pixhd, lambda_reconstruction: 0.0, lambda_diversity: 0.0, iterations: 600, sample_every: 200,
             width: 192, height: 64, batch_size: 4, upsample: transposed}
  oasis: {name: oasis, lambda_reconstruction: 0.0, lambda_diversity: 0.0, iterations: 600, sample_every: 200,
         width: 192, height: 64, batch_size: 4}
experiments:
  table3_source_only: {train: source, source: tusimple_train, seeds: [0]}
  # "Pix2pix" and "OASIS": every painted candidate of random scenes, no selection at either stage
  table3_pix2pix: {train: synthetic, source: tusimple_train, scenes: random, images: random, generator: pix2pixhd,
                   seeds: [0]}
  table3_oasis: {train: synthetic, source: tusimple_train, scenes: random, images: random, generator: oasis,
                 seeds: [0]}
  # "OASIS + our selection method": diverse scenes (eq. 5 + Algorithm 1) and diverse images
  table3_oasis_selection: {train: synthetic, source: tusimple_train, scenes: diverse, images: diverse,
                           generator: oasis, seeds: [0]}
