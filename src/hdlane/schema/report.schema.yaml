# The 'report' section of the hdlane config; config.schema.yaml refers to it and holds its default.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  report:
    type: object
    description: Report plots.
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
