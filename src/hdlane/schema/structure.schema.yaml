# The 'structure' section of the hdlane config; config.schema.yaml refers to it and holds its default.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  structure:
    type: object
    description: 'Lane-structure diversity: eigenlanes, scene distances, the diverse core set of masks.'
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
