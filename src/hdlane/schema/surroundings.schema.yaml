# The 'surroundings' section of the hdlane config; config.schema.yaml refers to it and holds its default.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  surroundings:
    type: object
    description: Candidate images per selected scene and the diverse selection among them (pairwise MS-SSIM).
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
