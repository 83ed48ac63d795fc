# The paper's sizes, for a GPU, used on top of config/config.yaml (with config/paper.yaml for its
# experiments and seeds):
#   snakemake --cores N results/metrics.json --configfile config/gpu.yaml
#   snakemake --cores N results/metrics.json --configfile config/paper.yaml config/gpu.yaml
# 768 x 256 masks and painted images, the paper's OASIS at OASIS's own size and recipe (71M / 22M
# parameters, both networks spectrally normalized, no photo or diversity terms), ERFNet and GANet at
# width 1.0, 100 candidates per scene. On a CPU one OASIS iteration at this size takes over 10 minutes
# (README, Benchmarks); no GPU was lent while this file was written, so its run time is not measured.
masks:
  width: 768              # the paper's
  height: 256
  line_width_px: 8        # the same share of the image as the default's 4 px at 384
detector:
  width: 1.0              # the paper's ERFNet
  input_width: 768        # the image below the cut, as the paper's 768 x 192
  input_height: 192
  precision: auto         # bf16 autocast where the GPU computes it natively, else fp16 with a gradient scaler
  threads: 4
  loader_workers: 4       # augmented batches built ahead of the GPU step, in pinned memory
  ganet:
    width: 1.0            # ResNet-18 (from scratch: no ImageNet weights are downloaded)
generator:
  name: oasis
  width: 768
  height: 256
  channels: 64
  n_blocks: 6
  z_dim: 64
  spade_hidden: 128
  d_channels: [128, 128, 256, 256, 512, 512]
  spectral_norm: [generator, discriminator]
  adam_beta1: 0.0         # OASIS's
  lr_g: 0.0001            # OASIS's ADE20K / COCO rates: lr_D = 4 x lr_G
  lr_d_factor: 4.0
  batch_size: 8
  iterations: 30000       # OASIS trains ~30k iterations on Cityscapes
  lambda_reconstruction: 0.0   # the paper's recipe: no photo or diversity terms
  lambda_diversity: 0.0
  precision: fp32         # what bf16 does to this GAN is not measured
  sample_every: 2000
  checkpoint_every: 1000
  keep_every: 5000
  threads: 4
surroundings:
  n_candidates: 100       # the paper's
  keep_candidates: selected   # paint, score and select in one pass; write the kept 5 of 100 (docs/benchmarks.md)
  device: auto            # all-pairs MS-SSIM on the GPU
generator_variants:       # Table III's models (config/table3.yaml, config/paper.yaml) at this size, not at their CPU 192 x 64
  oasis: {name: oasis, width: 768, height: 256, batch_size: 8, iterations: 30000, sample_every: 2000}
  pix2pixhd: {name: pix2pixhd, width: 768, height: 256, batch_size: 1, iterations: 30000, sample_every: 2000,
              upsample: transposed}   # the generator's widths above, pix2pixHD's own batch and upsampling
