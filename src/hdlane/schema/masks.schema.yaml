# The 'masks' section of the hdlane config; config.schema.yaml refers to it and holds its default.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  masks:
    type: object
    description: Lane masks and lane tables.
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
