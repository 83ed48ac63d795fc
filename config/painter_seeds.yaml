# Painter retrains: the default painters (lanes only, and the map's attributes) trained from
# generator seeds 0, 1 and 2, each painting the same scenes with the same image selection and
# per-image seeds, each read by detector seeds 0 and 1: six runs per row, whose sd and intervals
# cover the painter's draw as well as the detector's (the report resamples painters, then each
# painter's seeds). A lever measured with one painter is a lead unless it moves more than this
# spread (docs/experiments.md, "Painter retrains"). Used on top of config/config.yaml:
#   snakemake --cores 2 results/metrics.json --configfile config/config.yaml config/painter_seeds.yaml
# Four more painters and ten more detectors than the default run: about 45 more minutes on 2
# cores, from the default run's stage times. Any painted row retrains the same way: add
# painter_seeds to it (its generator variant's keys stay as they are).
generator_variants:
  attributes: {condition: lanes_attributes}   # the default run's, so the file also validates alone
experiments:
  ours: {train: synthetic, scenes: diverse, images: diverse, painter_seeds: [0, 1, 2], seeds: [0, 1]}
  ours_attributes: {train: synthetic, scenes: diverse, images: diverse, generator: attributes,
                    painter_seeds: [0, 1, 2], seeds: [0, 1]}
