# The 'generator_variants' section of the hdlane config; config.schema.yaml refers to it and holds its default.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  generator_variants:
    type: object
    description: 'More generators per source domain, by name, each the generator config with the keys given here
      changed (trained, sampled, scored and selected through the same rules and seeds; paths
      results/generator/<domain>+<name>/ and results/surroundings/<domain>+<name>/). An experiment paints with
      one through its generator key.'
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
        lambda_detector_features:
          type:
          - number
          - 'null'
          minimum: 0
          description: Weight of the detector-feature term (null = generator.lambda_detector_features; 0 = none).
          default: null
        detector_features_from:
          type:
          - string
          - 'null'
          description: The experiment whose detector judges the paintings (null = generator.detector_features_from).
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
