# The 'experiments' section of the hdlane config; config.schema.yaml refers to it and holds its default.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  experiments:
    type: object
    description: 'Experiments by name: what each detector is trained on, with which seeds.'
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
          description: "Detector training seeds; results are reported as mean \xB1 sd over the runs. A synthetic\
            \ experiment's runs share one painter unless painter_seeds is set."
          default:
          - 0
        painter_seeds:
          type:
          - array
          - 'null'
          items:
            type: integer
            minimum: 0
          minItems: 1
          uniqueItems: true
          description: 'Synthetic only: generator seeds, one painter each (its generator config retrained from that
            seed; the seed the config already has is that painter), every painter read by every seed of seeds, so
            the row''s sd and intervals cover the painter''s draw too (null = one painter, the config''s: an
            interval over seeds then covers the detector''s draw only). Paths
            results/generator/<painting>@p<seed>/, runs <experiment>-<domain>-p<seed>-s<seed>.'
          default: null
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
            - stroke_gaps
            - map_gaps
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
