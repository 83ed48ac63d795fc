# The 'source_preselection' section of the hdlane config; config.schema.yaml refers to it and holds its default.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  source_preselection:
    type: object
    description: "Thin a source domain's pose set to the n_frames least similar frames before anything is rendered\
      \ (the paper's pre-selection of 7,184 of >100,000 frames): lanes are projected for every pose without drawing,\
      \ their eigenlane scene distances computed on demand, frames picked farthest-first. Off while n_frames is null."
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
