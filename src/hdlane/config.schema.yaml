$schema: https://json-schema.org/draft/2020-12/schema
description: hdlane workflow configuration.
type: object
additionalProperties: false
properties:
  seed:
    type: integer
    description: Global seed (recorded in metadata; domains have their own seeds).
    default: 0
    minimum: 0
  tile_size_m:
    type: number
    description: Edge of a square map tile, metres.
    default: 200.0
    exclusiveMinimum: 0
  domains:
    type: object
    description: 'Domains by name: ''source'' (required) is learned from; others (kind culane/tusimple) are unseen target
      benchmarks.'
    default:
      source: {}
    propertyNames:
      pattern: ^[A-Za-z0-9_-]+$
      description: Letters, digits, '_' and '-' (a name is a path component; '+' joins a domain to a generator variant).
    additionalProperties:
      $ref: '#/$defs/domain'
      description: A target domain (same keys as source).
      default: {}
    required:
    - source
    properties:
      source:
        $ref: '#/$defs/domain'
        description: 'One domain: where its map, poses and camera come from.'
        default: {}
  masks:
    type: object
    description: Lane masks and lane tables.
    default: {}
    additionalProperties: false
    properties:
      attributes:
        type: boolean
        description: Also write an attribute map beside each mask (<frame>.attributes.png, the frames table's
          attributes column) - the lane lines in the class of their marking (white / yellow x solid / dashed / double,
          other colours), with the gaps of dashed lines where the map's dash pattern puts them. The slot masks, and so
          the detector's labels, do not change.
        default: true
      n_chunks:
        type: integer
        description: Number of shards the frames are split into (fixed, so the DAG is known).
        default: 2
        minimum: 1
      width:
        type: integer
        description: Mask (training) width, pixels.
        default: 384
        minimum: 8
      height:
        type: integer
        description: Mask (training) height, pixels.
        default: 128
        minimum: 8
      line_width_px:
        type: integer
        description: Thickness of a lane in the mask, pixels.
        default: 4
        minimum: 1
      lookahead_m:
        type: number
        description: Distance ahead at which lateral offsets rank the lanes, metres.
        default: 12.0
        exclusiveMinimum: 0
      max_left:
        type: integer
        description: Lane slots left of the vehicle. Held at 2 by the label contract (hdlane.labels) -- CULane's four
          lanes are the slots of the detector's heads and the generator's classes, and a flip mirrors 2 + 2.
        default: 2
        minimum: 2
        maximum: 2
      max_right:
        type: integer
        description: Lane slots right of the vehicle. Held at 2 by the label contract (hdlane.labels) -- CULane's four
          lanes are the slots of the detector's heads and the generator's classes, and a flip mirrors 2 + 2.
        default: 2
        minimum: 2
        maximum: 2
      near_m:
        type: number
        description: Near clipping distance in front of the camera, metres.
        default: 1.0
        exclusiveMinimum: 0
      max_range_m:
        type: number
        description: Far clipping distance, metres.
        default: 80.0
        exclusiveMinimum: 0
      kinds:
        type: array
        items:
          type: string
          enum:
          - lane_line
          - center_line
          - edge_line
          - virtual
          - guide_line
          - curb
          - road_border
          - other
        description: Marking kinds that count as lanes.
        default:
        - lane_line
        - center_line
        - edge_line
      include_unpainted:
        type: boolean
        description: Also label markings whose pattern is 'none' (missing paint).
        default: false
      max_heading_deg:
        type: number
        description: Markings more oblique than this to the vehicle are not lanes, degrees.
        default: 30.0
        exclusiveMinimum: 0
        maximum: 90
      max_lateral_m:
        type: number
        description: Markings farther to the side than this (at the look-ahead) are not lanes, metres.
        default: 10.0
        exclusiveMinimum: 0
      merge_distance_m:
        type: number
        description: Marking stretches closer than this laterally form one lane, metres.
        default: 0.8
        minimum: 0
      n_rows:
        type: integer
        description: Number of fixed rows at which lanes.parquet samples each lane.
        default: 50
        minimum: 2
      row_top:
        type: number
        description: Top sample row as a fraction of the mask height.
        default: 0.3
        minimum: 0
        maximum: 0.99
      culane_row_step:
        type: integer
        description: Row step of the .lines.txt points, camera pixels.
        default: 10
        minimum: 1
  source_preselection:
    type: object
    description: "Thin a source domain's pose set to the n_frames least similar frames before anything is rendered\
      \ (the paper's pre-selection of 7,184 of >100,000 frames): lanes are projected for every pose without drawing,\
      \ their eigenlane scene distances computed on demand, frames picked farthest-first. Off while n_frames is null."
    default: {}
    additionalProperties: false
    properties:
      n_frames:
        oneOf:
        - type: integer
          minimum: 1
        - type: 'null'
        description: Frames to keep per source domain (null = keep every pose, no pre-selection).
        default: null
      method:
        type: string
        enum:
        - kcenter
        - greedy
        description: "'kcenter': each pick is the frame least similar to all picked so far (removes duplicates\
          \ by construction); 'greedy': Algorithm 1's max-sum greedy."
        default: kcenter
      duplicate_distance:
        type: number
        minimum: 0
        description: "kcenter only: a frame within this scene distance of a picked frame is a duplicate and\
          \ never picked (so fewer than n_frames may remain; the count is reported)."
        default: 0.05
      workers:
        type: integer
        minimum: 1
        description: Threads of the streamed distance passes.
        default: 2
  structure:
    type: object
    description: 'Lane-structure diversity: eigenlanes, scene distances, the diverse core set of masks.'
    default: {}
    additionalProperties: false
    properties:
      rank:
        type: integer
        minimum: 1
        description: 'Number M of eigenlanes kept (Eigenlanes: 4).'
        default: 4
      center:
        type: boolean
        description: Subtract the mean lane before the SVD (PCA); Eigenlanes does not.
        default: false
      min_visible_fraction:
        type: number
        minimum: 0
        maximum: 1
        description: 'Lanes visible on fewer of the sample rows are rejected (Eigenlanes: H/4).'
        default: 0.25
      kappa:
        oneOf:
        - type: number
          minimum: 0
        - type: string
          enum:
          - auto
        description: Cost of a missing lane in eq. 5; 'auto' = 95th percentile of lane distances between random mask pairs.
        default: auto
      n_blocks:
        type: integer
        minimum: 1
        description: Row blocks of the scene distance table (jobs a cluster can run in parallel).
        default: 2
      distances:
        type: string
        enum:
        - table
        - on_demand
        description: "'table': the N x N scene distances are computed in n_blocks row blocks and stored (N^2 x 4 bytes:\
          \ 200 MB at N = 7,184), then selection and the report read rows from them; right while the table fits on\
          \ disk and rows are read many times. 'on_demand': no table; every row the selection needs is computed from\
          \ the eigenlane coefficients when asked (greedy: one streamed pass over all pairs for the seed pair, then one\
          \ row per pick, O(N (N + K)) time, O(N) memory), for pose sets far beyond what a table holds (N = 100,000:\
          \ 40 GB as a table). Both give the same selection."
        default: table
      workers:
        type: integer
        minimum: 1
        description: Threads of the on-demand selection's streamed pass (structure.distances = on_demand).
        default: 2
      K_scene:
        type: integer
        minimum: 1
        description: Number of masks in the diverse core set.
        default: 110
      method:
        type: string
        enum:
        - greedy
        - greedy_swap
        - literal
        - kcenter
        - random
        description: Selection algorithm (greedy_swap = consistent Algorithm 1 + 1-swap local search).
        default: greedy_swap
      seed:
        type: integer
        minimum: 0
        description: Seed for 'auto' kappa sampling and the random method.
        default: 0
  detector:
    type: object
    description: 'Lane detector: architecture, training and post-processing.'
    default: {}
    additionalProperties: false
    properties:
      name:
        type: string
        enum:
        - erfnet
        - ganet_small
        description: 'Detector from the registry: erfnet (segmentation into 4 lane slots + existence) or ganet_small
          (keypoints associated with their lane''s start point; its own options under detector.ganet).'
        default: erfnet
      width:
        type: number
        description: Channel-width multiplier (1.0 = the paper's ERFNet, 2.6M parameters).
        default: 0.5
        exclusiveMinimum: 0
      input_width:
        type: integer
        description: 'Network input width (multiple of 16; of 32 for ganet_small; the paper: 768).'
        default: 384
        minimum: 16
        multipleOf: 16
      input_height:
        type: integer
        description: 'Network input height (multiple of 16; the paper: 256), of the image below the cut.'
        default: 96
        minimum: 16
        multipleOf: 16
      steps:
        type: integer
        description: 'Training budget: optimizer steps of batch_size images, the same for every experiment (whatever its
          training-set size) unless the experiment sets its own steps.'
        default: 1000
        minimum: 1
      warmup_steps:
        type: integer
        description: Linear learning-rate warm-up before the poly decay.
        default: 100
        minimum: 0
      val_every:
        type: integer
        description: Score the model on its training domain's validation split every this many steps (and at the
          end); model.pt keeps the best-scoring step.
        default: 100
        minimum: 1
      source_val_fraction:
        type: number
        description: Share of the source frames held out (in blocks of source_val_block consecutive frames) as the
          validation split of source and synthetic runs.
        default: 0.1
        exclusiveMinimum: 0
        exclusiveMaximum: 1
      source_val_block:
        type: integer
        description: Consecutive source frames held out together (neighbouring frames of a drive look alike); a
          drive shorter than source_val_block / source_val_fraction frames holds out blocks of that share instead.
        default: 10
        minimum: 1
      horizon_margin:
        type: number
        description: 'cut_top: auto cuts this share of the image height less than the flat-ground horizon (lanes on
          hills reach above it).'
        default: 0.06
        minimum: 0
        maximum: 0.5
      precision:
        type: string
        enum:
        - auto
        - bf16
        - fp32
        description: '''auto'' = bf16 autocast where the device computes bf16 natively (CPUs with AVX512-BF16/AMX, most
          GPUs; weights, loss and batch-norm statistics stay fp32), else fp32. Recorded per run.'
        default: auto
      channels_last:
        type: boolean
        description: NHWC memory layout for training and inference (faster with oneDNN on CPU).
        default: true
      flip_probability:
        type: number
        description: Probability of a horizontal flip that also mirrors the slots (1<->4, 2<->3); 0 = off (a flip also
          mirrors the driving side).
        default: 0.0
        minimum: 0
        maximum: 1
      batch_size:
        type: integer
        description: Images per step. Steps matter more than images per step for separating the slots (600 steps of 4 did not, 1,000 of 2 did); 2 is the CPU default's budget, 4 the sharper instrument of config/paper.yaml.
        default: 2
        minimum: 1
      optimizer:
        type: string
        enum:
        - sgd
        - adam
        description: '''sgd'' (momentum, the reference setup from pretrained weights) or ''adam'' (from scratch on CPU budgets).'
        default: adam
      lr:
        type: number
        description: Peak learning rate (after warm-up; poly decay to 0 at the last step).
        default: 0.006
        exclusiveMinimum: 0
      momentum:
        type: number
        description: SGD momentum.
        default: 0.9
        minimum: 0
        maximum: 1
      weight_decay:
        type: number
        description: SGD weight decay.
        default: 0.0001
        minimum: 0
      poly_power:
        type: number
        description: Exponent of the poly learning-rate schedule.
        default: 0.9
        minimum: 0
      background_weight:
        type: number
        description: Cross-entropy weight of the background class.
        default: 0.4
        minimum: 0
      existence_weight:
        type: number
        description: Weight of the lane-existence BCE.
        default: 0.1
        minimum: 0
      rotation_deg:
        type: number
        description: Random rotation augmentation, +- degrees.
        default: 1.0
        minimum: 0
      augment:
        type: array
        items:
          type: string
          enum:
          - photometric
          - randconv
        uniqueItems: true
        description: 'Single-source augmentation beyond rotation (an experiment''s augment replaces it):
          ''photometric'' (per image: brightness, contrast, gamma, hue, blur, sensor noise) and ''randconv''
          (Xu et al. ICLR 2021: the batch passed through a random-weight convolution of random size, mixed with
          the original by a random share). [] = the paper''s rotation only.'
        default: []
      photometric:
        type: object
        description: Ranges of the photometric augmentation (each change applied to an image with probability p).
        default: {}
        additionalProperties: false
        properties:
          p:
            type: number
            description: Probability of each photometric change.
            default: 0.5
            minimum: 0
            maximum: 1
          brightness:
            type: number
            description: Additive brightness, +- this share of 255.
            default: 0.25
            minimum: 0
          contrast:
            type: number
            description: Contrast factor in [1 - c, 1 + c].
            default: 0.35
            minimum: 0
            maximum: 1
          gamma:
            type: number
            description: Gamma in [1 - g, 1 + g].
            default: 0.35
            minimum: 0
            maximum: 0.9
          hue_deg:
            type: number
            description: Hue rotation, +- degrees.
            default: 18.0
            minimum: 0
          blur_sigma:
            type: number
            description: Largest Gaussian blur sigma, pixels of the network input.
            default: 1.2
            minimum: 0
          noise:
            type: number
            description: Largest sensor-noise standard deviation, grey levels.
            default: 8.0
            minimum: 0
      randconv:
        type: object
        description: RandConv (Xu et al. ICLR 2021), applied to a training batch with probability p.
        default: {}
        additionalProperties: false
        properties:
          p:
            type: number
            description: Probability a batch is passed through a random convolution (else it is left as it is).
            default: 0.5
            minimum: 0
            maximum: 1
          kernel_sizes:
            type: array
            items:
              type: integer
              minimum: 1
            minItems: 1
            description: Kernel sizes a batch's convolution is drawn from (odd).
            default:
            - 1
            - 3
            - 5
            - 7
          mix:
            type: boolean
            description: Blend the convolved batch with the original by a share drawn from U(0, 1) (RandConv's RC-mix).
            default: true
      adapt:
        type:
        - string
        - 'null'
        enum:
        - max_squares
        - entropy
        - null
        description: 'Unsupervised domain adaptation to one target (an experiment''s adapt sets it; erfnet only): besides
          the source loss, a loss on unlabelled images of the target''s train split, never its labels.
          ''max_squares'' (Chen et al. ICCV 2019): -1/2 x mean over target pixels of the summed squared class
          probabilities; ''entropy'' (ADVENT''s MinEnt, Vu et al. CVPR 2019): mean per-pixel entropy / log(classes).
          null = none.'
        default: null
      adapt_weight:
        type:
        - number
        - 'null'
        minimum: 0
        description: 'Weight of the adaptation loss (null = the method''s published weight: max_squares 0.1, entropy
          0.001).'
        default: null
      device:
        type: string
        description: 'Where the detector trains and predicts (rules train_detector and predict): ''auto'' (CUDA if
          available), ''cpu'' or a torch device string.'
        default: auto
      threads:
        type: integer
        description: CPU threads per training/inference job.
        default: 1
        minimum: 1
      existence_threshold:
        type: number
        description: A lane slot is output when its existence probability exceeds this.
        default: 0.5
        minimum: 0
        maximum: 1
      point_threshold:
        type: number
        description: A row's arg-max is kept when its blurred probability exceeds this.
        default: 0.3
        minimum: 0
        maximum: 1
      blur:
        type: integer
        description: 'Box-blur size applied to probability maps before sampling rows (the reference: 9 at 976x208; scale with
          the input width).'
        default: 3
        minimum: 1
      lane_probability:
        type: string
        enum:
        - slot
        - argmax
        description: 'Per-slot map: the slot''s own probability (reference) or 1 - p(background) assigned to the most likely
          slot (for a network that finds lanes but does not separate slots; see docs/stages.md, stage "detector").'
        default: slot
      point_search:
        type: string
        enum:
        - row
        - track
        description: Per row arg-max over the whole row (reference) or tracked from the bottom within a window of the previous
          point.
        default: row
      track_window:
        type: number
        exclusiveMinimum: 0
        maximum: 1
        description: Tracking window as a share of the map width.
        default: 0.06
      reversal_slope:
        type:
        - number
        - 'null'
        exclusiveMinimum: 0
        description: Lane continuity (slot models) - of each decoded lane's points keep the most probable subsequence
          that never reverses direction between two consecutive steps both steeper than this (|dx/dy|), so a lane
          cannot zig-zag between two ridges of its map or hop back and forth (null = off, the reference decoder;
          1.5 = 30 px per 20-px CULane row). On the default run it removed every zig-zag lane (2-17 % of each run's)
          and raised every score by 0-3.6 points (docs/experiments.md).
        default: 1.5
      ganet:
        type: object
        description: 'GANet-small only (runs of ganet_small; an erfnet run ignores this block, so changing it reruns
          nothing of erfnet): its own width and learning rate, neck, LFA, targets and decoding; every other training
          option is the detector section''s. Input sizes must be multiples of 32.'
        default: {}
        additionalProperties: false
        properties:
          width:
            type:
            - number
            - 'null'
            exclusiveMinimum: 0
            description: 'Channel-width multiplier of the ResNet-18 backbone (1.0 = 64-128-256-512, 11.2M parameters;
              null = detector.width).'
            default: null
          lr:
            type:
            - number
            - 'null'
            exclusiveMinimum: 0
            description: 'Peak learning rate of ganet_small runs (null = detector.lr).'
            default: null
          input_width:
            type:
            - integer
            - 'null'
            minimum: 32
            description: 'Input width of ganet_small runs (null = detector.input_width); a multiple of 32.'
            default: null
          input_height:
            type:
            - integer
            - 'null'
            minimum: 32
            description: 'Input height of ganet_small runs (null = detector.input_height); a multiple of 32. Its heads
              work at 1/8 of it: 96 px give 12 keypoint rows, the reference''s 320 give 40.'
            default: null
          neck_channels:
            type: integer
            minimum: 4
            description: 'FPN channels at strides 8/16/32 (the reference: 64).'
            default: 64
          lfa_points:
            type: integer
            minimum: 1
            description: 'Sampling points of the LFA deformable convolution (the reference uses 7/5/3 by level; its aux
              loss pulls them onto the lane''s keypoints on the rows around).'
            default: 7
          heatmap_radius:
            type: integer
            minimum: 0
            description: Radius (cells of the 1/8 map) of the Gaussian around each keypoint in the heatmap target.
            default: 2
          keypoint_threshold:
            type: number
            exclusiveMinimum: 0
            exclusiveMaximum: 1
            description: 'A heatmap peak (1 x 3 horizontal maximum) above this is a keypoint (the reference: 0.4).'
            default: 0.4
          start_radius:
            type: number
            exclusiveMinimum: 0
            description: 'Start points closer than this (cells of the 1/8 map) are one lane''s (the reference: 5 px at
              input resolution).'
            default: 1.5
          assign_radius:
            type: number
            exclusiveMinimum: 0
            description: A keypoint joins the start point its offset points at when it lands within this many cells
              (2.5 chosen on the validation splits of both targets, 2026-12-17 - the offsets of far keypoints are less
              exact than 1.5 cells at a 12-row map - over 1.5 and 4.0, with min_points 3 and 4).
            default: 2.5
          min_points:
            type: integer
            minimum: 2
            description: 'Lanes with fewer keypoints are dropped (the reference: 10 at its 40-row map).'
            default: 4
  generator:
    type: object
    description: 'Surroundings generator (OASIS-style semantic image synthesis from lane labels only): size and training.
      The default is sized for 2 CPU cores; the paper''s scale is width 768, height 256, channels 64, n_blocks 6.'
    default: {}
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
        enum: [auto, bf16, fp32]
        description: 'Training arithmetic - bf16 runs G and D under bf16 autocast (weights, batch-norm statistics and
          losses stay fp32); auto = bf16 where the device computes it natively, else fp32. Default fp32: what bf16 does
          to GAN training was not measured on a machine with native bf16 (benchmarks/generator_speed.py times both).
          Recorded in train.json.'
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
        description: Training seed.
        default: 0
        minimum: 0
      threads:
        type: integer
        description: CPU threads of the training and synthesis jobs.
        default: 1
        minimum: 1
  generator_variants:
    type: object
    description: 'More generators per source domain, by name, each the generator config with the keys given here
      changed (trained, sampled, scored and selected through the same rules and seeds; paths
      results/generator/<domain>+<name>/ and results/surroundings/<domain>+<name>/). An experiment paints with
      one through its generator key.'
    default: {}
    propertyNames:
      pattern: ^[A-Za-z0-9_-]+$
      description: Letters, digits, '_' and '-' (the name is part of a path).
    additionalProperties:
      type: object
      description: One generator variant (keys left out or null are taken from generator).
      default: {}
      additionalProperties: false
      properties:
        name:
          type:
          - string
          - 'null'
          enum:
          - oasis
          - pix2pixhd
          - null
          description: Generator from the registry (null = generator.name).
          default: null
        condition:
          type:
          - string
          - 'null'
          enum:
          - lanes
          - lanes_attributes
          - null
          description: What the generator paints around (null = generator.condition).
          default: null
        width:
          type:
          - integer
          - 'null'
          minimum: 8
          description: Width of its painted images (null = generator.width).
          default: null
        height:
          type:
          - integer
          - 'null'
          minimum: 8
          description: Height of its painted images (null = generator.height).
          default: null
        batch_size:
          type:
          - integer
          - 'null'
          minimum: 1
          description: Image/label pairs per iteration (null = generator.batch_size).
          default: null
        upsample:
          type:
          - string
          - 'null'
          enum:
          - transposed
          - resize
          - null
          description: pix2pixhd's upsampling (null = generator.upsample).
          default: null
        iterations:
          type:
          - integer
          - 'null'
          minimum: 1
          description: Training iterations (null = generator.iterations).
          default: null
        sample_every:
          type:
          - integer
          - 'null'
          minimum: 0
          description: Iterations between progress grids (null = generator.sample_every).
          default: null
        lambda_reconstruction:
          type:
          - number
          - 'null'
          minimum: 0
          description: Weight of the photo reconstruction term (null = generator.lambda_reconstruction; 0 = the
            reference recipes, which have none).
          default: null
        lambda_diversity:
          type:
          - number
          - 'null'
          minimum: 0
          description: Weight of the diversity-sensitive term (null = generator.lambda_diversity; 0 = none).
          default: null
        diversity_cap:
          type:
          - number
          - 'null'
          exclusiveMinimum: 0
          description: The bound on the diversity term's ratio (null = generator.diversity_cap).
          default: null
        diversity_scale:
          type:
          - integer
          - 'null'
          minimum: 1
          description: The diversity term's comparison pool (null = generator.diversity_scale).
          default: null
        style_dim:
          type:
          - integer
          - 'null'
          minimum: 0
          description: pix2pixhd's per-image style vector (null = generator.style_dim).
          default: null
        diffaugment:
          type:
          - array
          - 'null'
          items:
            type: string
            enum:
            - color
            - translation
            - cutout
          uniqueItems: true
          description: DiffAugment policies (null = generator.diffaugment).
          default: null
  surroundings:
    type: object
    description: Candidate images per selected scene and the diverse selection among them (pairwise MS-SSIM).
    default: {}
    additionalProperties: false
    properties:
      n_candidates:
        type: integer
        description: Images painted per scene, each with its own seed (the paper 100).
        default: 20
        minimum: 2
      n_chunks:
        type: integer
        description: Shards of the scenes for synthesis and image selection (fixed, so the DAG is known).
        default: 2
        minimum: 1
      seed:
        type: integer
        description: Global seed of the per-image seeds, sha256(seed/scene/index).
        default: 0
        minimum: 0
      K_image:
        type: integer
        description: Images kept per scene (the paper 5); experiments may set their own.
        default: 5
        minimum: 1
      method:
        type: string
        enum:
        - greedy
        - greedy_swap
        - literal
        - kcenter
        - random
        description: Selection among a scene's candidates on 1 - MS-SSIM (see structure.method).
        default: greedy_swap
      analysis_height:
        type:
        - integer
        - 'null'
        description: Height the candidates are resized to for MS-SSIM (null = as painted). MS-SSIM needs a shorter
          side above 160 px for its 5 scales; smaller images use fewer scales with renormalized weights.
        default: null
        minimum: 11
      consistency_candidates:
        type: integer
        description: Painted candidates per scene (the first by index) the source-only detector reads for the label
          consistency figure (its F1 against the scene's lanes vs on held-out source photos); needs an experiment that
          trains detector.name on the source photos, else the figure is left out.
        default: 5
        minimum: 1
  experiments:
    type: object
    description: 'Experiments by name: what each detector is trained on, with which seeds.'
    default:
      source_only:
        train: source
        seeds:
        - 0
      target_only:
        train: target
        seeds:
        - 0
    additionalProperties:
      type: object
      description: One experiment.
      default: {}
      additionalProperties: false
      properties:
        train:
          type: string
          enum:
          - source
          - target
          - synthetic
          - scene_photos
          description: '''source'': the source photos (evaluated on every target); ''target'': each target''s own training
            split (evaluated on that target: an upper bound); ''synthetic'': painted images of a scene set (below),
            evaluated on every target; ''scene_photos'': the source photos of a scene set (scenes below), unpainted,
            evaluated on every target: the control that tells the masks chosen from the images painted.'
          default: source
        scenes:
          type: string
          enum:
          - diverse
          - random
          description: 'Synthetic only: the scene set, ''diverse'' (structure.method on eq. 5) or ''random'' (K_scene
            masks drawn at random with structure.seed).'
          default: diverse
        images:
          type: string
          enum:
          - diverse
          - random
          description: 'Synthetic only: which candidates of each scene to keep, ''diverse'' (surroundings.method on
            1 - MS-SSIM) or ''random'' (drawn with the run''s seed).'
          default: diverse
        K_image:
          type:
          - integer
          - 'null'
          minimum: 1
          description: 'Synthetic only: images kept per scene (null = surroundings.K_image).'
          default: null
        seeds:
          type: array
          items:
            type: integer
            minimum: 0
          minItems: 1
          description: "Training seeds; results are reported as mean \xB1 sd."
          default:
          - 0
        steps:
          type:
          - integer
          - 'null'
          minimum: 1
          description: Optimizer steps of this experiment's runs (null = detector.steps); set it only to break the equal
            budget on purpose.
          default: null
        detectors:
          type:
          - array
          - 'null'
          items:
            type: string
            enum:
            - erfnet
            - ganet_small
          minItems: 1
          uniqueItems: true
          description: 'Detectors this experiment trains, each with the same data, seeds and budget (null = the
            top-level detectors).'
          default: null
        source:
          type:
          - string
          - 'null'
          description: 'Source and synthetic only: the source domain it trains on (null = the HD-map source domain);
            a domain with from_benchmark set makes it a Table III run.'
          default: null
        generator:
          type:
          - string
          - 'null'
          description: 'Synthetic only: the generator that paints its images, a name in generator_variants (null =
            the generator config). Scenes and image selection follow the experiment''s own scenes / images keys.'
          default: null
        with_source_photos:
          type: boolean
          description: 'Synthetic only: train on the painted set plus the source training photos (beyond the paper).'
          default: false
        augment:
          type:
          - array
          - 'null'
          items:
            type: string
            enum:
            - photometric
            - randconv
          uniqueItems: true
          description: The single-source augmentation of this experiment's runs (null = detector.augment).
          default: null
        adapt:
          type:
          - string
          - 'null'
          enum:
          - max_squares
          - entropy
          - null
          description: 'Source only: adapt to each target with its unlabelled train images (detector.adapt): one run per
            target, scored on that target only. A reference row that sees target images, never target labels.'
          default: null
  detectors:
    type:
    - array
    - 'null'
    items:
      type: string
      enum:
      - erfnet
      - ganet_small
    minItems: 1
    uniqueItems: true
    description: 'Detectors every experiment trains (null = [detector.name]), so Tables I and II get one row per
      experiment and detector, as the paper''s. Runs of detector.name keep the id <experiment>-<domain>-s<seed>;
      the others are <experiment>-<detector>-<domain>-s<seed>, and their rows read ''<experiment> - <detector>''.'
    default: null
  report:
    type: object
    description: Report plots.
    default: {}
    additionalProperties: false
    properties:
      curvature_bins:
        type: integer
        description: Number of bins of the curvature histogram.
        default: 30
        minimum: 2
      selection_ablation:
        type: array
        items:
          type: string
        description: Experiments in the HD-map selection-ablation table (what the detector is trained on, the
          controls beside the paper's rows), in order; names not run are skipped.
        default:
        - source_only
        - source_augmented
        - photos_of_scenes
        - random
        - scenes_only
        - images_only
        - ours
        - ours_attributes
        - ours_plus_photos
      table3:
        type: array
        items:
          type: string
        description: Experiments in Table III (a benchmark's train split as the source, as the paper ran it), in
          order; names not run are skipped (config/table3.yaml declares them).
        default:
        - table3_source_only
        - table3_pix2pix
        - table3_oasis
        - table3_oasis_selection
      fig4:
        type: object
        description: 'The K_image ablation (Fig. 4): which experiment is each bar (null = leave the bar out).'
        default: {}
        additionalProperties: false
        properties:
          random_10:
            type:
            - string
            - 'null'
            description: Experiment with random 10 of each scene's candidates.
            default: fig4_random10
          diverse_2:
            type:
            - string
            - 'null'
            description: Experiment with the diverse 2.
            default: fig4_diverse2
          diverse_5:
            type:
            - string
            - 'null'
            description: Experiment with the diverse 5 (the paper's choice).
            default: ours
          diverse_10:
            type:
            - string
            - 'null'
            description: Experiment with the diverse 10.
            default: fig4_diverse10
$defs:
  domain:
    type: object
    description: 'One domain, the source or a target: where its map, poses and camera come from (the schema of
      domains.source and of every other entry of domains).'
    additionalProperties: false
    properties:
      kind:
        type: string
        enum:
        - source
        - culane
        - tusimple
        description: 'What the domain is: the source to learn from, or a target benchmark written in CULane or TuSimple
          layout.'
        default: source
      from_benchmark:
        type:
        - string
        - 'null'
        description: 'Source domains only: the name of a target domain whose benchmark train split (its train_gt.txt
          images and seg labels) is this source (Table III as the paper ran it) instead of an HD map; its map, poses,
          camera, render and photos keys are then unused, and its runs are not scored on that target. null = an
          HD-map source.'
        default: null
      seed:
        type: integer
        description: Seed of everything random in this domain.
        default: 1
        minimum: 0
      frame_prefix:
        type: string
        pattern: ^[A-Za-z0-9_-]{1,32}$
        description: Prefix of generated frame ids.
        default: f
      cut_top:
        type:
        - number
        - string
        description: Share of the image height above the horizon that the detector cuts away before resizing
          its images of this domain (CULane practice; the reference cuts 240 of 590 rows). 'auto' = the camera's
          flat-ground horizon minus detector.horizon_margin, or for a dataset root without a camera the benchmark's
          reference cut (CULane 240/590, TuSimple 160/720); a number in [0, 0.9] is taken as given.
        default: auto
        pattern: ^auto$
        minimum: 0
        maximum: 0.9
      map:
        type: object
        description: HD map input.
        default: {}
        additionalProperties: false
        properties:
          kind:
            type: string
            enum:
            - synthetic
            - lanelet2
            - opendrive
            - tiles
            description: synthetic world, a Lanelet2 .osm file, an OpenDRIVE .xodr file, or a canonical tile folder.
            default: synthetic
          path:
            type:
            - string
            - 'null'
            description: Path of the .osm file, .xodr file or tile folder (lanelet2/opendrive/tiles).
            default: null
          origin:
            type:
            - array
            - 'null'
            items:
              type: number
            minItems: 3
            maxItems: 3
            description: '[lat, lon, h] of the local ENU origin for Lanelet2; null = centre of the map.'
            default: null
      road:
        type: object
        description: Road convention of the synthetic world (used when map.kind is synthetic).
        default: {}
        additionalProperties: false
        properties:
          n_roads:
            type: integer
            description: Number of independent roads.
            default: 6
            minimum: 1
          road_length_m:
            type: number
            description: Length of each road in metres.
            default: 1200.0
            minimum: 50
          road_spacing_m:
            type: number
            description: Distance between road start points, metres (keeps roads apart).
            default: 3000.0
            minimum: 100
          lanes_per_direction:
            type: array
            description: '[min, max] lanes per travel direction (1..5).'
            default:
            - 1
            - 4
            items:
              type: integer
              minimum: 1
            minItems: 2
            maxItems: 2
          one_way_probability:
            type: number
            description: Probability that a road is one-way.
            default: 0.2
            minimum: 0
            maximum: 1
          lane_width_m:
            type: array
            description: '[min, max] lane width in metres; one width is drawn per road.'
            default:
            - 2.7
            - 3.9
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          min_radius_m:
            type: number
            description: Smallest curve radius, metres.
            default: 120.0
            minimum: 1
          max_radius_m:
            type: number
            description: Largest curve radius, metres.
            default: 1500.0
            minimum: 1
          straight_length_m:
            type: array
            description: '[min, max] length of straight elements, metres.'
            default:
            - 40.0
            - 250.0
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          transition_length_m:
            type: array
            description: '[min, max] length of clothoid-like transitions, metres.'
            default:
            - 20.0
            - 80.0
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          arc_length_m:
            type: array
            description: '[min, max] length of constant-curvature arcs, metres.'
            default:
            - 40.0
            - 250.0
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          max_grade:
            type: number
            description: Largest road grade (rise over run) of the hill profile.
            default: 0.06
            minimum: 0
            maximum: 0.3
          section_length_m:
            type: array
            description: '[min, max] length between lane-count changes, metres.'
            default:
            - 200.0
            - 600.0
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          taper_length_m:
            type: number
            description: Length over which an added or dropped lane opens or closes, metres.
            default: 60.0
            minimum: 1
          dash_length_m:
            type: number
            description: Painted length of a dash, metres.
            default: 3.0
            exclusiveMinimum: 0
          gap_length_m:
            type: number
            description: Gap between dashes, metres.
            default: 6.0
            exclusiveMinimum: 0
          marking_width_m:
            type: number
            description: Painted width of markings, metres.
            default: 0.15
            exclusiveMinimum: 0
          center_line_styles:
            type: object
            description: Relative weights of centre-line styles (colour_pattern) on two-way roads. Weights left out are
              0.
            default:
              yellow_solid_solid: 0.4
              yellow_dashed: 0.2
              yellow_solid: 0.2
              white_dashed: 0.2
            additionalProperties: false
            properties:
              yellow_solid_solid:
                type: number
                description: Weight of a yellow solid solid centre line.
                default: 0.0
                minimum: 0
              yellow_dashed:
                type: number
                description: Weight of a yellow dashed centre line.
                default: 0.0
                minimum: 0
              yellow_solid:
                type: number
                description: Weight of a yellow solid centre line.
                default: 0.0
                minimum: 0
              white_dashed:
                type: number
                description: Weight of a white dashed centre line.
                default: 0.0
                minimum: 0
              white_solid:
                type: number
                description: Weight of a white solid centre line.
                default: 0.0
                minimum: 0
              white_solid_solid:
                type: number
                description: Weight of a white solid solid centre line.
                default: 0.0
                minimum: 0
          solid_lane_line_probability:
            type: number
            description: Probability that a lane line is solid instead of dashed.
            default: 0.15
            minimum: 0
            maximum: 1
          edge_line_probability:
            type: number
            description: Probability that a road side has a painted edge line.
            default: 0.85
            minimum: 0
            maximum: 1
          missing_marking_probability:
            type: number
            description: Probability that a marking has an unpainted (missing) stretch.
            default: 0.1
            minimum: 0
            maximum: 1
          missing_stretch_m:
            type: array
            description: '[min, max] length of a missing stretch, metres.'
            default:
            - 30.0
            - 120.0
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          shoulder_m:
            type: array
            description: '[min, max] asphalt beyond the edge line, metres.'
            default:
            - 0.3
            - 2.5
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
      poses:
        type: object
        description: Vehicle poses.
        default: {}
        additionalProperties: false
        properties:
          kind:
            type: string
            enum:
            - synthetic
            - table
            description: Sample along the map's drivable lanes, or read a poses table.
            default: synthetic
          path:
            type:
            - string
            - 'null'
            description: Poses table (Parquet or CSV) when kind is table.
            default: null
          n_frames:
            type: integer
            description: Number of frames to sample.
            default: 600
            minimum: 1
          spacing_m:
            type: number
            description: Spacing of candidate poses along each lane, metres.
            default: 8.0
            exclusiveMinimum: 0
          lateral_jitter_m:
            type: number
            description: Uniform lateral offset from the lane centre, +- metres.
            default: 0.25
            minimum: 0
          yaw_jitter_deg:
            type: number
            description: Std. dev. of heading noise, degrees.
            default: 1.0
            minimum: 0
          pitch_jitter_deg:
            type: number
            description: Std. dev. of pitch noise (suspension), degrees.
            default: 0.4
            minimum: 0
          roll_jitter_deg:
            type: number
            description: Std. dev. of roll noise, degrees.
            default: 0.3
            minimum: 0
          min_lane_length_m:
            type: number
            description: Lanes shorter than this get no poses, metres.
            default: 20.0
            minimum: 0
      camera:
        type: object
        description: Camera calibration.
        default: {}
        additionalProperties: false
        properties:
          kind:
            type: string
            enum:
            - synthetic
            - file
            description: Build from the convention below, or read a calibration file.
            default: synthetic
          path:
            type:
            - string
            - 'null'
            description: Calibration YAML/JSON when kind is file (see hdlane.camera).
            default: null
          synthetic:
            type: object
            description: Camera convention used when camera.kind is synthetic.
            default: {}
            additionalProperties: false
            properties:
              width:
                type: integer
                description: Image width, pixels.
                default: 1920
                minimum: 1
              height:
                type: integer
                description: Image height, pixels.
                default: 640
                minimum: 1
              hfov_deg:
                type: number
                description: Horizontal field of view, degrees.
                default: 80.0
                minimum: 1
                maximum: 170
              height_m:
                type: number
                description: Camera height above the ground, metres.
                default: 1.6
                exclusiveMinimum: 0
              pitch_deg:
                type: number
                description: Downward pitch of the camera, degrees.
                default: 3.0
                minimum: -30
                maximum: 30
              forward_m:
                type: number
                description: Camera position ahead of the vehicle origin, metres.
                default: 1.5
              k1:
                type: number
                description: Radial distortion coefficient k1 (0 = pinhole).
                default: 0.0
              principal_row:
                type: number
                description: Principal point row as a fraction of the image height.
                default: 0.5
                exclusiveMinimum: 0
                maximum: 0.99
      photos:
        type: object
        description: Where the source photos come from. 'render' paints them from the map (the synthetic world);
          'folder' / 'table' read the photos of your own mapping drive, one per pose, at the calibration's size (target
          domains read benchmark.root instead).
        default: {}
        additionalProperties: false
        properties:
          kind:
            type: string
            enum:
            - render
            - folder
            - table
            description: render, a folder of photos named by frame id, or a table (CSV/Parquet) of frame_id -> photo path.
            default: render
          path:
            type:
            - string
            - 'null'
            description: The photo folder (folder) or the table (table); relative photo paths in a table are relative to
              the table's folder.
            default: null
          pattern:
            type: string
            pattern: \{frame_id\}
            description: File name of a frame's photo inside the folder, with {frame_id} (folder kind).
            default: '{frame_id}.jpg'
      render:
        type: object
        description: Photo rendering of the domain.
        default: {}
        additionalProperties: false
        properties:
          style:
            type: object
            description: Distribution each photo's style is drawn from (categories override parts of it).
            default: {}
            additionalProperties: false
            properties:
              lighting:
                type: object
                description: Relative weights of the lighting conditions. Weights left out are 0.
                default:
                  day: 0.6
                  overcast: 0.4
                additionalProperties: false
                properties:
                  day:
                    type: number
                    description: Weight of day lighting.
                    default: 0.0
                    minimum: 0
                  overcast:
                    type: number
                    description: Weight of overcast lighting.
                    default: 0.0
                    minimum: 0
                  dusk:
                    type: number
                    description: Weight of dusk lighting.
                    default: 0.0
                    minimum: 0
                  night:
                    type: number
                    description: Weight of night lighting.
                    default: 0.0
                    minimum: 0
              asphalt:
                type: array
                description: '[min, max] grey level of the asphalt.'
                default:
                - 70.0
                - 120.0
                items:
                  type: number
                minItems: 2
                maxItems: 2
              asphalt_tint:
                type: array
                description: '[min, max] warm/cool tint of the asphalt, percent.'
                default:
                - -6.0
                - 6.0
                items:
                  type: number
                minItems: 2
                maxItems: 2
              grounds:
                type: array
                items:
                  type: string
                  enum:
                  - grass
                  - dirt
                  - concrete
                minItems: 1
                description: Off-road ground kinds to draw from.
                default:
                - grass
                - dirt
                - concrete
              marking_fade:
                type: array
                description: '[min, max] paint wear (0 fresh, 1 invisible).'
                default:
                - 0.0
                - 0.35
                items:
                  type: number
                minItems: 2
                maxItems: 2
              vehicles:
                type: array
                description: '[min, max] other vehicles on the lanes ahead.'
                default:
                - 0
                - 3
                items:
                  type: integer
                minItems: 2
                maxItems: 2
              shadow_probability:
                type: number
                description: Probability of cast shadows on the road (day/dusk).
                default: 0.3
                minimum: 0
                maximum: 1
              shadow_strength:
                type: array
                description: '[min, max] darkening of cast shadows.'
                default:
                - 0.25
                - 0.5
                items:
                  type: number
                minItems: 2
                maxItems: 2
              shadows:
                type: array
                description: '[min, max] number of cast shadows.'
                default:
                - 1
                - 3
                items:
                  type: integer
                minItems: 2
                maxItems: 2
              roadside_density:
                type: array
                description: '[min, max] share of the map''s roadside objects drawn.'
                default:
                - 0.3
                - 0.9
                items:
                  type: number
                minItems: 2
                maxItems: 2
              glare_probability:
                type: number
                description: Probability of sun or headlight glare.
                default: 0.0
                minimum: 0
                maximum: 1
              arrow_probability:
                type: number
                description: Probability of road arrows ahead.
                default: 0.0
                minimum: 0
                maximum: 1
              noise:
                type: array
                description: '[min, max] sensor noise (std. dev., grey levels).'
                default:
                - 1.0
                - 5.0
                items:
                  type: number
                minItems: 2
                maxItems: 2
              blur_probability:
                type: number
                description: Probability of a slight blur.
                default: 0.2
                minimum: 0
                maximum: 1
              exposure:
                type: array
                description: '[min, max] exposure multiplier.'
                default:
                - 0.85
                - 1.15
                items:
                  type: number
                minItems: 2
                maxItems: 2
          supersample:
            type: integer
            description: Render at this multiple of the output size and downsample (anti-aliasing is always on).
            default: 1
            minimum: 1
            maximum: 4
          max_range_m:
            type: number
            description: Farthest geometry drawn, metres.
            default: 120.0
            minimum: 10
          n_chunks:
            type: integer
            description: Shards the photos are rendered in (fixed, so the DAG is known).
            default: 2
            minimum: 1
          sessions:
            type:
            - integer
            - 'null'
            minimum: 1
            description: 'Source only: the drive is this many sessions, contiguous stretches of the route (poses in
              frame order) each with its own surroundings drawn once from style (lighting, asphalt, ground, roadside
              density, traffic, marking wear, camera noise and exposure) plus small per-frame jitter, as a real
              mapping drive is a few drives on a few days. null: every frame''s style drawn on its own (how a
              benchmark is sampled across many drives; targets always are).'
            default: null
          session_jitter:
            type: number
            minimum: 0
            maximum: 1
            description: 'Source with sessions only: per-frame spread around the session''s look, as a share of each
              style range (standard deviation, clipped to the range).'
            default: 0.1
      benchmark:
        type: object
        description: Benchmark splits of a target domain (ignored for the source).
        default: {}
        additionalProperties: false
        properties:
          root:
            type:
            - string
            - 'null'
            description: A real dataset root in this domain's layout (CULane with list/test.txt,
              list/test_split/, list/train_gt.txt; TuSimple with test_label.json and train_gt.txt). Set, it replaces
              the rendered benchmark and the world/photo rules of this domain do not run; null = render it.
            default: null
          n_test:
            type: integer
            description: Test frames.
            default: 180
            minimum: 1
          n_val:
            type: integer
            description: Validation frames (for model selection; never the test split).
            default: 40
            minimum: 0
          n_train:
            type: integer
            description: Training frames (for the target-only upper bound).
            default: 200
            minimum: 0
          categories:
            type: object
            description: Relative share of each CULane test category (CULane's own test split by default).
            default: {}
            additionalProperties: false
            properties:
              normal:
                type: number
                description: Share of 'normal' test frames.
                default: 9621
                minimum: 0
              crowd:
                type: number
                description: Share of 'crowd' test frames.
                default: 8113
                minimum: 0
              hlight:
                type: number
                description: Share of 'hlight' test frames.
                default: 486
                minimum: 0
              shadow:
                type: number
                description: Share of 'shadow' test frames.
                default: 930
                minimum: 0
              noline:
                type: number
                description: Share of 'noline' test frames.
                default: 4067
                minimum: 0
              arrow:
                type: number
                description: Share of 'arrow' test frames.
                default: 890
                minimum: 0
              curve:
                type: number
                description: Share of 'curve' test frames.
                default: 422
                minimum: 0
              cross:
                type: number
                description: Share of 'cross' test frames.
                default: 3122
                minimum: 0
              night:
                type: number
                description: Share of 'night' test frames.
                default: 7029
                minimum: 0
