# The paper's full comparison, used on top of config/config.yaml:
#   snakemake --cores N results/metrics.json --configfile config/paper.yaml
# Adds Fig. 4's K_image ablation and runs every experiment with 3 seeds, so each difference in the
# report carries a paired-bootstrap interval combined over seeds, and trains ERFNet and GANet-small
# for every experiment of Tables I and II (Fig. 4: ERFNet). The headline painted rows (ours,
# ours_attributes) also retrain their painter from 3 generator seeds, each read by the 3 detector
# seeds, so their intervals cover the painter's draw, which moves a painted row as much as the
# detector's (docs/experiments.md, "Painter retrains"); the other painted rows share the seed-0
# painters and their intervals cover the detector's draw only. On 2 CPU cores this is 123
# detector runs (3–6 min each, by CPU, at batch 4) and 8 painters; with a GPU, also raise the sizes
# below towards the paper's (commented values: 768 x 256 masks and painted images, ERFNet width
# 1.0, 100 candidates).
masks:
  attributes: true      # for generator_variants.attributes (ours_attributes)
  width: 384            # paper: 768
  height: 128           # paper: 256
detector:
  batch_size: 4         # twice the default's images per step: the sharper instrument (docs/benchmarks.md)
  width: 0.5            # paper: 1.0
  input_width: 384      # paper: 768 (the image below the cut)
  input_height: 96      # paper: 192
  ganet:
    width: 0.5          # paper: 1.0 (ResNet-18; it starts from ImageNet weights, here from scratch)
surroundings:
  n_candidates: 20      # paper: 100
# Tables I and II: one row per experiment and detector ("Source only - ERFNet", "Ours - GANet", ...)
generator_variants:
  attributes: {condition: lanes_attributes}
  # Table III's SIS models as the paper trains them (no photo or diversity terms), at 192 x 64, batch 4
  # as the README's Table III was measured (leave out the size keys to paint at generator's)
  pix2pixhd: {name: pix2pixhd, lambda_reconstruction: 0.0, lambda_diversity: 0.0, iterations: 600, sample_every: 200,
             width: 192, height: 64, batch_size: 4, upsample: transposed}
  oasis: {name: oasis, lambda_reconstruction: 0.0, lambda_diversity: 0.0, iterations: 600, sample_every: 200,
         width: 192, height: 64, batch_size: 4}
domains:                         # Table III: the TuSimple-like train split as the source (config/table3.yaml)
  source: {}
  tusimple: {kind: tusimple}
  tusimple_train: {kind: source, from_benchmark: tusimple}
detectors: [erfnet, ganet_small]
experiments:
  source_only: {train: source, seeds: [0, 1, 2]}
  target_only: {train: target, seeds: [0, 1, 2]}
  random:      {train: synthetic, scenes: random,  images: random,  seeds: [0, 1, 2]}
  scenes_only: {train: synthetic, scenes: diverse, images: random,  seeds: [0, 1, 2]}
  images_only: {train: synthetic, scenes: random,  images: diverse, seeds: [0, 1, 2]}
  ours:        {train: synthetic, scenes: diverse, images: diverse, painter_seeds: [0, 1, 2], seeds: [0, 1, 2]}
  ours_attributes: {train: synthetic, scenes: diverse, images: diverse, generator: attributes,
                    painter_seeds: [0, 1, 2], seeds: [0, 1, 2]}
  # The controls and reference rows of the default config, with three seeds (ERFNet: the adaptation
  # losses act on slot probabilities, which GANet-small has not)
  photos_of_scenes: {train: scene_photos, scenes: diverse, seeds: [0, 1, 2]}
  ours_plus_photos: {train: synthetic, scenes: diverse, images: diverse, with_source_photos: true, seeds: [0, 1, 2]}
  source_augmented: {train: source, augment: [photometric, randconv], seeds: [0, 1, 2]}
  max_squares: {train: source, adapt: max_squares, seeds: [0, 1, 2], detectors: [erfnet]}
  entropy:     {train: source, adapt: entropy, seeds: [0, 1, 2], detectors: [erfnet]}   # ADVENT's MinEnt
  # Fig. 4: random 10 of the candidates vs diverse 2 / 5 (= ours) / 10, on the diverse scenes
  # Table III as the paper ran it (one detector family, as the paper's table)
  table3_source_only:     {train: source, source: tusimple_train, seeds: [0, 1, 2], detectors: [erfnet]}
  table3_pix2pix:         {train: synthetic, source: tusimple_train, scenes: random, images: random,
                           generator: pix2pixhd, seeds: [0, 1, 2], detectors: [erfnet]}
  table3_oasis:           {train: synthetic, source: tusimple_train, scenes: random, images: random,
                           generator: oasis, seeds: [0, 1, 2], detectors: [erfnet]}
  table3_oasis_selection: {train: synthetic, source: tusimple_train, scenes: diverse, images: diverse,
                           generator: oasis, seeds: [0, 1, 2], detectors: [erfnet]}
  fig4_random10:  {train: synthetic, scenes: diverse, images: random,  K_image: 10, seeds: [0, 1, 2], detectors: [erfnet]}
  fig4_diverse2:  {train: synthetic, scenes: diverse, images: diverse, K_image: 2,  seeds: [0, 1, 2], detectors: [erfnet]}
  fig4_diverse10: {train: synthetic, scenes: diverse, images: diverse, K_image: 10, seeds: [0, 1, 2], detectors: [erfnet]}
