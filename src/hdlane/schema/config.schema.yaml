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
    $ref: masks.schema.yaml#/$defs/masks
    default: {}
  source_preselection:
    $ref: source_preselection.schema.yaml#/$defs/source_preselection
    default: {}
  structure:
    $ref: structure.schema.yaml#/$defs/structure
    default: {}
  detector:
    $ref: detector.schema.yaml#/$defs/detector
    default: {}
  generator:
    $ref: generator.schema.yaml#/$defs/generator
    default: {}
  generator_variants:
    $ref: generator_variants.schema.yaml#/$defs/generator_variants
    default: {}
  surroundings:
    $ref: surroundings.schema.yaml#/$defs/surroundings
    default: {}
  experiments:
    $ref: experiments.schema.yaml#/$defs/experiments
    default:
      source_only:
        train: source
        seeds:
        - 0
      target_only:
        train: target
        seeds:
        - 0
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
    $ref: report.schema.yaml#/$defs/report
    default: {}
$defs:
  domain:
    $ref: domain.schema.yaml#/$defs/domain
