# The 'detector' section of the hdlane config; config.schema.yaml refers to it and holds its default.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  detector:
    type: object
    description: 'Lane detector: architecture, training and post-processing.'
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
        - fp16
        - fp32
        description: '''auto'' = bf16 autocast where the device computes bf16 natively (CPUs with AVX512-BF16/AMX, most
          GPUs; weights, loss and batch-norm statistics stay fp32), fp16 autocast with a gradient scaler on a CUDA GPU
          without bf16, else fp32. Recorded per run.'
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
        description: Images per step. Steps matter more than images per step for separating the slots (600 steps
          of 4 did not, 1,000 of 2 did); 2 is the CPU default's budget, 4 the sharper instrument of config/paper.yaml.
        default: 2
        minimum: 1
      pretrained:
        type: object
        description: 'ImageNet weights for a detector''s backbone, from a local file (nothing is downloaded), per
          detector; null = from scratch (the CPU default). ganet_small - torchvision''s ResNet-18 state dict
          (resnet18-f37072fd.pth, the file torchvision.models.resnet18(weights=IMAGENET1K_V1) fetches), at width 1.0;
          erfnet - the ERFNet authors'' ImageNet-pretrained encoder (erfnet_encoder_pretrained.pth.tar of
          Eromera/erfnet_pytorch), at width 1.0. Key names are mapped, missing and unexpected keys reported in
          train.json, a shape mismatch refused naming the key. The paper''s detectors start from such weights.'
        additionalProperties: false
        properties:
          erfnet:
            type:
            - string
            - 'null'
            description: The ERFNet authors' ImageNet-pretrained encoder (a checkpoint with a state_dict, keys
              module.features.encoder.*), or null.
            default: null
          ganet_small:
            type:
            - string
            - 'null'
            description: torchvision's ResNet-18 ImageNet state dict (keys conv1, bn1, layer1..4, fc), or null.
            default: null
        default: {}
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
          - stroke_gaps
          - map_gaps
        uniqueItems: true
        description: 'Single-source augmentation beyond rotation (an experiment''s augment replaces it):
          ''photometric'' (per image: brightness, contrast, gamma, hue, blur, sensor noise), ''randconv''
          (Xu et al. ICLR 2021: the batch passed through a random-weight convolution of random size, mixed with
          the original by a random share), and two beyond the paper for painted sets whose strokes are solid
          (labels unchanged): ''stroke_gaps'' (the lanes'' paint erased in random stretches) and ''map_gaps''
          (erased where the HD map has no paint, the gaps of dashed markings; needs masks.attributes). [] =
          the paper''s rotation only.'
        default: []
      painted_augment:
        type: array
        items:
          type: string
          enum:
          - photometric
          - randconv
          - stroke_gaps
          - map_gaps
        uniqueItems: true
        description: 'Augmentation added, beside detector.augment, to the runs trained on paintings of an HD map''s
          masks (train: synthetic from a map source) whose experiment names no augment. map_gaps (the default,
          beyond the paper): a lanes-only label draws a dashed marking as one line, so the painter paints it
          solid; the detector then sees each painted lane''s paint erased where the map has none, as on the
          photos (docs/experiments.md, "Breaking the painted strokes in the pipeline"). [] = painted runs
          train as the paper''s. A benchmark-fed painted run (Table III) has no map and gets none.'
        default:
        - map_gaps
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
      stroke_gaps:
        type: object
        description: 'Breaking painted strokes (augment: stroke_gaps): per image and lane slot, with probability
          p, the lane''s label rows run in stretches of run_rows rows, each kept with a share drawn from keep
          and else painted over with the road beside the stroke. The label stays continuous.'
        default: {}
        additionalProperties: false
        properties:
          p:
            type: number
            description: Probability a lane of an image is broken (else its stroke is left whole).
            default: 0.5
            minimum: 0
            maximum: 1
          keep:
            type: array
            items:
              type: number
              minimum: 0
              maximum: 1
            minItems: 2
            maxItems: 2
            description: Range of the share of a broken lane's stretches that keep their paint, drawn per lane.
            default:
            - 0.3
            - 0.7
          run_rows:
            type: array
            items:
              type: integer
              minimum: 1
            minItems: 2
            maxItems: 2
            description: Lengths of the stretches, in rows of the network input (both ends included).
            default:
            - 4
            - 12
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
      loader_workers:
        type: integer
        description: Worker processes that build each step's augmented batch ahead of the training step (pinned
          memory on CUDA); 0 = in the training process, the 2-core default. The batches are the same either way (each
          is computed from its step number), so this is a run option, not part of the training config.
        default: 0
        minimum: 0
      image_cache_gb:
        type: number
        description: A training, validation or adaptation set is decoded, cut and resized once and held in memory
          while it takes at most this many GB (8-bit images and labels at the input size); a larger one is decoded per
          batch (in the loader_workers) instead, as CULane's 88,880 train frames (52 GB at 768 x 192) need. The
          batches are the same either way, so this is a run option, not part of the training config.
        default: 16
        minimum: 0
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
