# The 'generator' section of the hdlane config; config.schema.yaml refers to it and holds its default.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  generator:
    type: object
    description: 'Surroundings generator (OASIS-style semantic image synthesis from lane labels only): size and training.
      The default is sized for 2 CPU cores; the paper''s scale is width 768, height 256, channels 64, n_blocks 6.'
    additionalProperties: false
    properties:
      name:
        type: string
        enum:
        - oasis
        - pix2pixhd
        description: Generator from the registry (oasis = OASIS, the paper's; pix2pixhd = pix2pixHD without its VGG loss).
        default: pix2pixhd
      condition:
        type: string
        enum:
        - lanes
        - lanes_attributes
        description: What the generator paints around - the lane slots only (the paper's), or the slots plus the HD
          map's marking attributes (white / yellow x solid / dashed / double, dashes where the map puts them; needs
          masks.attributes). The detector's labels are the slots either way.
        default: lanes
      occluders:
        type: boolean
        description: Beyond the paper - condition the painter on other vehicles too. It learns from each source
          photo's occluder mask (the rendered photos' .occluders.png; photos of a folder or table have none) drawn
          over the lane label as one more class, and each painting borrows the vehicles of a training photo picked
          by its seed, so painted sets show lanes hidden behind traffic as photos do. The detector's label keeps
          the whole lanes.
        default: false
      width:
        type: integer
        description: Width of the painted images (a multiple of 2^(n_blocks-1) for oasis, 2^n_downsample for pix2pixhd;
          the paper 768).
        default: 384
        minimum: 8
      height:
        type: integer
        description: Height of the painted images (a multiple of 2^(n_blocks-1) for oasis, 2^n_downsample for pix2pixhd;
          the paper 256).
        default: 128
        minimum: 8
      channels:
        type: integer
        description: Base channel width ch of the generator (OASIS 64; block widths 16/16/16/8/4/2/1 x ch). pix2pixhd
          - its stem width, doubled at each downsampling (reference 64).
        default: 8
        minimum: 1
      n_blocks:
        type: integer
        description: SPADE residual blocks (OASIS 6); the latent grid is the image size / 2^(n_blocks-1). pix2pixhd - its
          residual blocks at the bottleneck (reference 9). At most 6 for oasis.
        default: 4
        minimum: 2
        maximum: 9
      n_downsample:
        type: integer
        description: pix2pixhd only - stride-2 convolutions before the residual blocks (reference 4).
        default: 3
        minimum: 1
        maximum: 6
      upsample:
        type: string
        enum: [transposed, resize]
        description: pix2pixhd only - how the generator upsamples back from its bottleneck - transposed = the
          reference's 3 x 3 stride-2 transposed convs; resize = nearest 2x resize + 3 x 3 conv, which paints no
          checkerboard (Odena et al., Distill 2016).
        default: resize
      adam_beta1:
        type: number
        description: Adam's first-moment decay for both networks (OASIS 0, pix2pixHD 0.5); the second is 0.999.
        default: 0.5
        minimum: 0
        exclusiveMaximum: 1
      precision:
        type: string
        enum: [auto, bf16, fp16, fp32]
        description: 'Training arithmetic - bf16 (or fp16, through one gradient scaler for both networks) runs G and D
          under autocast (weights, batch-norm statistics and losses stay fp32); auto = bf16 where the device computes
          it natively, fp16 on a CUDA GPU without bf16, else fp32. Default fp32: on a CPU with
          native bf16 the painter in bf16 at 1.4x the iterations (about equal time) painted brighter, smoother markings
          and its detector read both targets worse (docs/experiments.md, one seed). Recorded in train.json.'
        default: fp32
      spectral_norm:
        type: array
        description: oasis only - the networks whose convolutions are spectrally normalized (OASIS - both). The CPU
          default normalizes neither - at its widths and 600 iterations the painted lanes are barely readable with
          it (label consistency 0.002 against 0.36 without; docs/stages.md, stage "generator").
        items: {type: string, enum: [generator, discriminator]}
        uniqueItems: true
        default: []
      n_discriminators:
        type: integer
        description: pix2pixhd only - PatchGAN discriminators at full, 1/2, 1/4 ... resolution (reference 2).
        default: 2
        minimum: 1
        maximum: 4
      lambda_feat:
        type: number
        description: pix2pixhd only - weight of the discriminator feature-matching loss (reference 10).
        default: 10.0
        minimum: 0
      z_dim:
        type: integer
        description: Noise channels fed to every SPADE layer with the labels (OASIS 64). pix2pixhd - stacked onto its
          one-hot label input (0 = the deterministic reference, one image per label).
        default: 16
        minimum: 0
      spade_hidden:
        type: integer
        description: Hidden channels of each SPADE's label+noise network (OASIS 128).
        default: 16
        minimum: 1
      spatial_noise:
        type: boolean
        description: false = one noise vector per image broadcast over space (OASIS 3D noise); true = a noise field
          on the latent grid (local variation).
        default: false
      d_channels:
        type: array
        items:
          type: integer
          minimum: 1
        minItems: 2
        description: Widths of the U-Net discriminator's encoder blocks (OASIS 128,128,256,256,512,512). pix2pixhd - the
          4 x 4 conv widths of each PatchGAN (reference 64,128,256,512).
        default:
        - 16
        - 32
        - 32
        - 64
      device:
        type: string
        description: '''auto'' (CUDA when available), ''cpu'' or a torch device string.'
        default: auto
      lr_g:
        type: number
        description: Generator learning rate (Adam, betas 0 and 0.999; OASIS Cityscapes 4e-4).
        default: 0.0004
        exclusiveMinimum: 0
      lr_d_factor:
        type: number
        description: Discriminator learning rate as a multiple of lr_g (OASIS 4).
        default: 4.0
        exclusiveMinimum: 0
      batch_size:
        type: integer
        description: Image/label pairs per iteration.
        default: 1
        minimum: 1
      iterations:
        type: integer
        description: Training iterations (one G step and one D step each).
        default: 1800
        minimum: 1
      lambda_reconstruction:
        type: number
        description: Weight of the L1 between the mean of two paintings of a label (two noise draws) and the label's own
          photo (first-moment matching, Yang et al. ICLR 2019 "Diversity-sensitive conditional GANs"; beyond both
          reference recipes, which have no pixel loss). 0 turns it off. Needs photos drawn where the labels were (an
          HD-map source renders both from one pose; a benchmark's image and seg label are one frame).
        default: 10.0
        minimum: 0
      lambda_diversity:
        type: number
        description: Weight of the diversity-sensitive term -min(mean|G(z1)-G(z2)| / mean|z1-z2|, diversity_cap) of the
          same paper, so the noise changes the painting. 0 turns it off. Either term > 0 paints every label twice
          per G step.
        default: 8.0
        minimum: 0
      diversity_cap:
        type: number
        description: The bound tau on the diversity term's ratio (the paper's min(., tau)), which keeps G from buying
          it with saturated pixels.
        default: 1.0
        exclusiveMinimum: 0
      diversity_scale:
        type: integer
        description: The diversity term compares the two paintings after an average pool of this many pixels a side
          (1 = per pixel, the paper's). Larger rewards only changes of the look (light, tint, layout), not of
          texture such as streaks (beyond the paper).
        default: 8
        minimum: 1
      reconstruction_lane_margin:
        type:
        - integer
        - 'null'
        description: The photo term (lambda_reconstruction) leaves out the label's lane strokes widened by this many
          pixels a side, so the markings are painted by the critic's judgement alone (beyond the paper). A lanes-only
          label draws a lane as one continuous line and cannot say where the photo's dashes are, so an L1 to the
          photo is smallest for the per-pixel median of the photos, which is paint wherever dashes cover half of a
          lane's rows. null = every pixel (Yang et al.'s term).
        default: null
        minimum: 0
      lambda_detector_features:
        type: number
        description: Weight of a lane-aware perceptual term (beyond the paper) - the L1 between the mean of two
          paintings' features and the label's photo's features in the encoder of a detector trained on the source
          photos (experiment detector_features_from; ERFNet's 1/4 and 1/8 stages, each divided by the photo
          features' mean size), so the paintings show a lane as a detector sees one in the photos. 0 turns it off;
          > 0 makes the painter wait for that detector. Needs photos drawn where the labels were, as
          lambda_reconstruction does.
        default: 0.0
        minimum: 0
      detector_features_from:
        type: string
        description: The experiment whose detector judges the paintings for lambda_detector_features (train - source,
          the primary detector erfnet, its first seed, on the painting's source domain).
        default: source_only
      style_dim:
        type: integer
        description: pix2pixhd only - a per-image style vector of this many noise values that sets a scale and shift
          after each of the generator's top-level instance norms (AdaIN), so the noise can change an image's global
          look (its light), which the norms otherwise remove (0 = none, the reference; beyond it).
        default: 0
        minimum: 0
      diffaugment:
        type: array
        items:
          type: string
          enum:
          - color
          - translation
          - cutout
        uniqueItems: true
        description: 'DiffAugment (Zhao et al. NeurIPS 2020; pix2pixhd): what the discriminator sees, real and fake
          pairs alike, goes through these differentiable augmentations (translation moves the label with the image).
          [] = off, the reference recipe.'
        default: []
      lambda_labelmix:
        type: number
        description: Weight of the LabelMix consistency loss (OASIS 5 on Cityscapes; 0 turns it off).
        default: 5.0
        minimum: 0
      ema_decay:
        type: number
        description: Decay of the EMA generator used for sampling (with a warm-up min(decay, (1+t)/(10+t))).
        default: 0.999
        minimum: 0
        maximum: 1
      bn_refresh_batches:
        type: integer
        description: Batches of labels run through the EMA generator to recompute its batch-norm statistics before
          it samples or is saved.
        default: 10
        minimum: 1
      log_every:
        type: integer
        description: Iterations between progress lines.
        default: 50
        minimum: 1
      sample_every:
        type: integer
        description: Iterations between sample grids of fixed labels and seeds (0 = only at the end).
        default: 600
        minimum: 0
      checkpoint_every:
        type: integer
        description: Iterations between writes of the resumable latest checkpoint.
        default: 100
        minimum: 1
      keep_every:
        type: integer
        description: Iterations between kept snapshots iter_<n>.pt (0 = keep none).
        default: 400
        minimum: 0
      seed:
        type: integer
        description: Training seed. A generator variant that changes only this key is the same painter drawn
          again; an experiment's painter_seeds retrains its painter from several (config/painter_seeds.yaml), the
          measure of what a retrain alone moves a painted row.
        default: 0
        minimum: 0
      threads:
        type: integer
        description: CPU threads of the training job. Synthesis runs one thread per scene chunk, the chunks
          side by side (surroundings.n_chunks).
        default: 1
        minimum: 1
