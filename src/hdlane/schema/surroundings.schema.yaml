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
      keep_candidates:
        type: string
        enum:
        - all
        - selected
        description: all = every candidate is written as a PNG (rules synthesize, image_similarity, select_images_chunk;
          a changed K_image reruns only the selection). selected = one rule per chunk (paint_and_select) paints each
          scene's candidates in memory, scores and selects them for every K the config asks for, and writes only the
          selected images, the random-image runs' draws and keep_all_scenes whole scenes - the same selections byte
          for byte, about a twentieth of the bytes at K_image 5 of 100; a changed K_image repaints. The paper's size
          needs selected (docs/benchmarks.md).
        default: all
      keep_all_scenes:
        type: integer
        description: With keep_candidates selected, scenes (spread over the scene table) whose every candidate is kept,
          for the label-consistency figure and the Fig. 5 grid; ignored with all (every scene is kept whole).
        default: 12
        minimum: 1
      device:
        type: string
        description: Where all-pairs MS-SSIM runs. auto = the torch path on CUDA when available, else the OpenCV path
          on the CPU (faster there); cpu = the OpenCV path; any other torch device string (cuda, cuda:1) = the torch
          path there. The paths agree to about 1e-6.
        default: auto
