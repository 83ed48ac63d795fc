# Painter retrains: the default painters trained again from generator seeds 1 and 2 (a variant that
# changes only generator.seed), each painting the same scenes with the same image selection and
# per-image seeds, each read by two detector seeds. The spread of these rows is what a painter
# retrain alone moves a painted row: a lever measured with one painter is a lead unless it moves
# more (docs/experiments.md, "Painter retrains"). Used on top of config/config.yaml:
#   snakemake --cores 2 results/metrics.json --configfile config/config.yaml config/painter_seeds.yaml
# Four more painters and ten more detectors: about 45 more minutes on 2 cores, from the default
# run's stage times (the study itself ran beside other work). Any variant retrains the same way:
# its keys plus seed, e.g. {occluders: true, seed: 1}.
generator_variants:
  attributes: {condition: lanes_attributes}   # the default run's, so the file also validates alone
  retrain1: {seed: 1}
  retrain2: {seed: 2}
  attributes_retrain1: {condition: lanes_attributes, seed: 1}
  attributes_retrain2: {condition: lanes_attributes, seed: 2}
experiments:
  ours: {train: synthetic, scenes: diverse, images: diverse, seeds: [0, 1]}
  ours_attributes: {train: synthetic, scenes: diverse, images: diverse, generator: attributes, seeds: [0, 1]}
  ours_p1: {train: synthetic, scenes: diverse, images: diverse, generator: retrain1, seeds: [0, 1]}
  ours_p2: {train: synthetic, scenes: diverse, images: diverse, generator: retrain2, seeds: [0, 1]}
  ours_attributes_p1: {train: synthetic, scenes: diverse, images: diverse, generator: attributes_retrain1,
                       seeds: [0, 1]}
  ours_attributes_p2: {train: synthetic, scenes: diverse, images: diverse, generator: attributes_retrain2,
                       seeds: [0, 1]}
