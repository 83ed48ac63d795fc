# One domain's keys: domains.source and every target entry (config.schema.yaml) refer to it.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  domain:
    type: object
    description: 'One domain, the source or a target: where its map, poses and camera come from (the schema of
      domains.source and of every other entry of domains).'
    additionalProperties: false
    properties:
      kind:
        type: string
        enum:
        - source
        - culane
        - tusimple
        description: 'What the domain is: the source to learn from, or a target benchmark written in CULane or TuSimple
          layout.'
        default: source
      from_benchmark:
        type:
        - string
        - 'null'
        description: 'Source domains only: the name of a target domain whose benchmark train split (its train_gt.txt
          images and seg labels) is this source (Table III as the paper ran it) instead of an HD map; its map, poses,
          camera, render and photos keys are then unused, and its runs are not scored on that target. null = an
          HD-map source.'
        default: null
      seed:
        type: integer
        description: Seed of everything random in this domain.
        default: 1
        minimum: 0
      frame_prefix:
        type: string
        pattern: ^[A-Za-z0-9_-]{1,32}$
        description: Prefix of generated frame ids.
        default: f
      cut_top:
        type:
        - number
        - string
        description: Share of the image height above the horizon that the detector cuts away before resizing
          its images of this domain (CULane practice; the reference cuts 240 of 590 rows). 'auto' = the camera's
          flat-ground horizon minus detector.horizon_margin, or for a dataset root without a camera the benchmark's
          reference cut (CULane 240/590, TuSimple 160/720); a number in [0, 0.9] is taken as given.
        default: auto
        pattern: ^auto$
        minimum: 0
        maximum: 0.9
      map:
        type: object
        description: HD map input.
        default: {}
        additionalProperties: false
        properties:
          kind:
            type: string
            enum:
            - synthetic
            - lanelet2
            - opendrive
            - tiles
            description: synthetic world, a Lanelet2 .osm file, an OpenDRIVE .xodr file, or a canonical tile folder.
            default: synthetic
          path:
            type:
            - string
            - 'null'
            description: Path of the .osm file, .xodr file or tile folder (lanelet2/opendrive/tiles).
            default: null
          origin:
            type:
            - array
            - 'null'
            items:
              type: number
            minItems: 3
            maxItems: 3
            description: '[lat, lon, h] of the local ENU origin for Lanelet2; null = centre of the map.'
            default: null
      road:
        type: object
        description: Road convention of the synthetic world (used when map.kind is synthetic).
        default: {}
        additionalProperties: false
        properties:
          n_roads:
            type: integer
            description: Number of independent roads.
            default: 6
            minimum: 1
          road_length_m:
            type: number
            description: Length of each road in metres.
            default: 1200.0
            minimum: 50
          road_spacing_m:
            type: number
            description: Distance between road start points, metres (keeps roads apart).
            default: 3000.0
            minimum: 100
          lanes_per_direction:
            type: array
            description: '[min, max] lanes per travel direction (1..5).'
            default:
            - 1
            - 4
            items:
              type: integer
              minimum: 1
            minItems: 2
            maxItems: 2
          one_way_probability:
            type: number
            description: Probability that a road is one-way.
            default: 0.2
            minimum: 0
            maximum: 1
          lane_width_m:
            type: array
            description: '[min, max] lane width in metres; one width is drawn per road.'
            default:
            - 2.7
            - 3.9
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          min_radius_m:
            type: number
            description: Smallest curve radius, metres.
            default: 120.0
            minimum: 1
          max_radius_m:
            type: number
            description: Largest curve radius, metres.
            default: 1500.0
            minimum: 1
          straight_length_m:
            type: array
            description: '[min, max] length of straight elements, metres.'
            default:
            - 40.0
            - 250.0
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          transition_length_m:
            type: array
            description: '[min, max] length of clothoid-like transitions, metres.'
            default:
            - 20.0
            - 80.0
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          arc_length_m:
            type: array
            description: '[min, max] length of constant-curvature arcs, metres.'
            default:
            - 40.0
            - 250.0
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          max_grade:
            type: number
            description: Largest road grade (rise over run) of the hill profile.
            default: 0.06
            minimum: 0
            maximum: 0.3
          section_length_m:
            type: array
            description: '[min, max] length between lane-count changes, metres.'
            default:
            - 200.0
            - 600.0
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          taper_length_m:
            type: number
            description: Length over which an added or dropped lane opens or closes, metres.
            default: 60.0
            minimum: 1
          dash_length_m:
            type: number
            description: Painted length of a dash, metres.
            default: 3.0
            exclusiveMinimum: 0
          gap_length_m:
            type: number
            description: Gap between dashes, metres.
            default: 6.0
            exclusiveMinimum: 0
          marking_width_m:
            type: number
            description: Painted width of markings, metres.
            default: 0.15
            exclusiveMinimum: 0
          center_line_styles:
            type: object
            description: Relative weights of centre-line styles (colour_pattern) on two-way roads. Weights left out are
              0.
            default:
              yellow_solid_solid: 0.4
              yellow_dashed: 0.2
              yellow_solid: 0.2
              white_dashed: 0.2
            additionalProperties: false
            properties:
              yellow_solid_solid:
                type: number
                description: Weight of a yellow solid solid centre line.
                default: 0.0
                minimum: 0
              yellow_dashed:
                type: number
                description: Weight of a yellow dashed centre line.
                default: 0.0
                minimum: 0
              yellow_solid:
                type: number
                description: Weight of a yellow solid centre line.
                default: 0.0
                minimum: 0
              white_dashed:
                type: number
                description: Weight of a white dashed centre line.
                default: 0.0
                minimum: 0
              white_solid:
                type: number
                description: Weight of a white solid centre line.
                default: 0.0
                minimum: 0
              white_solid_solid:
                type: number
                description: Weight of a white solid solid centre line.
                default: 0.0
                minimum: 0
          solid_lane_line_probability:
            type: number
            description: Probability that a lane line is solid instead of dashed.
            default: 0.15
            minimum: 0
            maximum: 1
          edge_line_probability:
            type: number
            description: Probability that a road side has a painted edge line.
            default: 0.85
            minimum: 0
            maximum: 1
          missing_marking_probability:
            type: number
            description: Probability that a marking has an unpainted (missing) stretch.
            default: 0.1
            minimum: 0
            maximum: 1
          missing_stretch_m:
            type: array
            description: '[min, max] length of a missing stretch, metres.'
            default:
            - 30.0
            - 120.0
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
          shoulder_m:
            type: array
            description: '[min, max] asphalt beyond the edge line, metres.'
            default:
            - 0.3
            - 2.5
            items:
              type: number
              minimum: 0
            minItems: 2
            maxItems: 2
      poses:
        type: object
        description: Vehicle poses.
        default: {}
        additionalProperties: false
        properties:
          kind:
            type: string
            enum:
            - synthetic
            - table
            description: Sample along the map's drivable lanes, or read a poses table.
            default: synthetic
          path:
            type:
            - string
            - 'null'
            description: Poses table (Parquet or CSV) when kind is table.
            default: null
          n_frames:
            type: integer
            description: Number of frames to sample.
            default: 600
            minimum: 1
          spacing_m:
            type: number
            description: Spacing of candidate poses along each lane, metres.
            default: 8.0
            exclusiveMinimum: 0
          lateral_jitter_m:
            type: number
            description: Uniform lateral offset from the lane centre, +- metres.
            default: 0.25
            minimum: 0
          yaw_jitter_deg:
            type: number
            description: Std. dev. of heading noise, degrees.
            default: 1.0
            minimum: 0
          pitch_jitter_deg:
            type: number
            description: Std. dev. of pitch noise (suspension), degrees.
            default: 0.4
            minimum: 0
          roll_jitter_deg:
            type: number
            description: Std. dev. of roll noise, degrees.
            default: 0.3
            minimum: 0
          min_lane_length_m:
            type: number
            description: Lanes shorter than this get no poses, metres.
            default: 20.0
            minimum: 0
      camera:
        type: object
        description: Camera calibration.
        default: {}
        additionalProperties: false
        properties:
          kind:
            type: string
            enum:
            - synthetic
            - file
            description: Build from the convention below, or read a calibration file.
            default: synthetic
          path:
            type:
            - string
            - 'null'
            description: Calibration YAML/JSON when kind is file (see hdlane.camera).
            default: null
          synthetic:
            type: object
            description: Camera convention used when camera.kind is synthetic.
            default: {}
            additionalProperties: false
            properties:
              width:
                type: integer
                description: Image width, pixels.
                default: 1920
                minimum: 1
              height:
                type: integer
                description: Image height, pixels.
                default: 640
                minimum: 1
              hfov_deg:
                type: number
                description: Horizontal field of view, degrees.
                default: 80.0
                minimum: 1
                maximum: 170
              height_m:
                type: number
                description: Camera height above the ground, metres.
                default: 1.6
                exclusiveMinimum: 0
              pitch_deg:
                type: number
                description: Downward pitch of the camera, degrees.
                default: 3.0
                minimum: -30
                maximum: 30
              forward_m:
                type: number
                description: Camera position ahead of the vehicle origin, metres.
                default: 1.5
              k1:
                type: number
                description: Radial distortion coefficient k1 (0 = pinhole).
                default: 0.0
              principal_row:
                type: number
                description: Principal point row as a fraction of the image height.
                default: 0.5
                exclusiveMinimum: 0
                maximum: 0.99
      photos:
        type: object
        description: Where the source photos come from. 'render' paints them from the map (the synthetic world);
          'folder' / 'table' read the photos of your own mapping drive, one per pose, at the calibration's size (target
          domains read benchmark.root instead).
        default: {}
        additionalProperties: false
        properties:
          kind:
            type: string
            enum:
            - render
            - folder
            - table
            description: render, a folder of photos named by frame id, or a table (CSV/Parquet) of frame_id -> photo path.
            default: render
          path:
            type:
            - string
            - 'null'
            description: The photo folder (folder) or the table (table); relative photo paths in a table are relative to
              the table's folder.
            default: null
          pattern:
            type: string
            pattern: \{frame_id\}
            description: File name of a frame's photo inside the folder, with {frame_id} (folder kind).
            default: '{frame_id}.jpg'
      render:
        type: object
        description: Photo rendering of the domain.
        default: {}
        additionalProperties: false
        properties:
          style:
            type: object
            description: Distribution each photo's style is drawn from (categories override parts of it).
            default: {}
            additionalProperties: false
            properties:
              lighting:
                type: object
                description: Relative weights of the lighting conditions. Weights left out are 0.
                default:
                  day: 0.6
                  overcast: 0.4
                additionalProperties: false
                properties:
                  day:
                    type: number
                    description: Weight of day lighting.
                    default: 0.0
                    minimum: 0
                  overcast:
                    type: number
                    description: Weight of overcast lighting.
                    default: 0.0
                    minimum: 0
                  dusk:
                    type: number
                    description: Weight of dusk lighting.
                    default: 0.0
                    minimum: 0
                  night:
                    type: number
                    description: Weight of night lighting.
                    default: 0.0
                    minimum: 0
              asphalt:
                type: array
                description: '[min, max] grey level of the asphalt.'
                default:
                - 70.0
                - 120.0
                items:
                  type: number
                minItems: 2
                maxItems: 2
              asphalt_tint:
                type: array
                description: '[min, max] warm/cool tint of the asphalt, percent.'
                default:
                - -6.0
                - 6.0
                items:
                  type: number
                minItems: 2
                maxItems: 2
              grounds:
                type: array
                items:
                  type: string
                  enum:
                  - grass
                  - dirt
                  - concrete
                minItems: 1
                description: Off-road ground kinds to draw from.
                default:
                - grass
                - dirt
                - concrete
              marking_fade:
                type: array
                description: '[min, max] paint wear (0 fresh, 1 invisible).'
                default:
                - 0.0
                - 0.35
                items:
                  type: number
                minItems: 2
                maxItems: 2
              vehicles:
                type: array
                description: '[min, max] other vehicles on the lanes ahead.'
                default:
                - 0
                - 3
                items:
                  type: integer
                minItems: 2
                maxItems: 2
              shadow_probability:
                type: number
                description: Probability of cast shadows on the road (day/dusk).
                default: 0.3
                minimum: 0
                maximum: 1
              shadow_strength:
                type: array
                description: '[min, max] darkening of cast shadows.'
                default:
                - 0.25
                - 0.5
                items:
                  type: number
                minItems: 2
                maxItems: 2
              shadows:
                type: array
                description: '[min, max] number of cast shadows.'
                default:
                - 1
                - 3
                items:
                  type: integer
                minItems: 2
                maxItems: 2
              roadside_density:
                type: array
                description: '[min, max] share of the map''s roadside objects drawn.'
                default:
                - 0.3
                - 0.9
                items:
                  type: number
                minItems: 2
                maxItems: 2
              glare_probability:
                type: number
                description: Probability of sun or headlight glare.
                default: 0.0
                minimum: 0
                maximum: 1
              arrow_probability:
                type: number
                description: Probability of road arrows ahead.
                default: 0.0
                minimum: 0
                maximum: 1
              noise:
                type: array
                description: '[min, max] sensor noise (std. dev., grey levels).'
                default:
                - 1.0
                - 5.0
                items:
                  type: number
                minItems: 2
                maxItems: 2
              blur_probability:
                type: number
                description: Probability of a slight blur.
                default: 0.2
                minimum: 0
                maximum: 1
              exposure:
                type: array
                description: '[min, max] exposure multiplier.'
                default:
                - 0.85
                - 1.15
                items:
                  type: number
                minItems: 2
                maxItems: 2
          supersample:
            type: integer
            description: Render at this multiple of the output size and downsample (anti-aliasing is always on).
            default: 1
            minimum: 1
            maximum: 4
          max_range_m:
            type: number
            description: Farthest geometry drawn, metres.
            default: 120.0
            minimum: 10
          n_chunks:
            type: integer
            description: Shards the photos are rendered in (fixed, so the DAG is known).
            default: 2
            minimum: 1
          sessions:
            type:
            - integer
            - 'null'
            minimum: 1
            description: 'Source only: the drive is this many sessions, contiguous stretches of the route (poses in
              frame order) each with its own surroundings drawn once from style (lighting, asphalt, ground, roadside
              density, traffic, marking wear, camera noise and exposure) plus small per-frame jitter, as a real
              mapping drive is a few drives on a few days. null: every frame''s style drawn on its own (how a
              benchmark is sampled across many drives; targets always are).'
            default: null
          session_jitter:
            type: number
            minimum: 0
            maximum: 1
            description: 'Source with sessions only: per-frame spread around the session''s look, as a share of each
              style range (standard deviation, clipped to the range).'
            default: 0.1
      benchmark:
        type: object
        description: Benchmark splits of a target domain (ignored for the source).
        default: {}
        additionalProperties: false
        properties:
          root:
            type:
            - string
            - 'null'
            description: A real dataset root in this domain's layout (CULane as downloaded, with list/test.txt,
              list/test_split/, list/train_gt.txt, list/val_gt.txt, the images, .lines.txt and laneseg_label_w16/;
              TuSimple as set by layout). Set, it replaces the rendered benchmark and the world/photo rules of this
              domain do not run; null = render it.
            default: null
          layout:
            type: string
            enum: [official, converted]
            description: 'How a TuSimple root is laid out (CULane''s download is read as it is, either way): official
              = as TuSimple distributes it (train_set.zip and test_set.zip unpacked into the root, their clips/ merged,
              test_label.json beside; rule tusimple_conversion writes the seg labels and lists under
              results/datasets/<domain>); converted = the root already has train_gt.txt, val_gt.txt, seg labels,
              label_data_val.json and test_label.json (the layout hdlane renders).'
            default: official
          tusimple_labels:
            type: object
            description: 'An official-layout TuSimple root: which of its label files make which split. The default
              is SCNN''s and lanedet''s split: 0313 + 0601 train (3,268 frames), 0531 validates (358).'
            default: {}
            additionalProperties: false
            properties:
              train:
                type: array
                items: {type: string}
                minItems: 1
                description: Label files (JSON lines, relative to the root) of the train split.
                default: [label_data_0313.json, label_data_0601.json]
              val:
                type: array
                items: {type: string}
                minItems: 1
                description: Label files of the validation split (checkpoint selection; never a training frame).
                default: [label_data_0531.json]
              test:
                type: string
                description: The test label file (2,782 frames in the download).
                default: test_label.json
          n_test:
            type: integer
            description: Test frames.
            default: 180
            minimum: 1
          n_val:
            type: integer
            description: Validation frames (for model selection; never the test split).
            default: 40
            minimum: 0
          n_train:
            type: integer
            description: Training frames (for the target-only upper bound).
            default: 200
            minimum: 0
          categories:
            type: object
            description: Relative share of each CULane test category (CULane's own test split by default).
            default: {}
            additionalProperties: false
            properties:
              normal:
                type: number
                description: Share of 'normal' test frames.
                default: 9621
                minimum: 0
              crowd:
                type: number
                description: Share of 'crowd' test frames.
                default: 8113
                minimum: 0
              hlight:
                type: number
                description: Share of 'hlight' test frames.
                default: 486
                minimum: 0
              shadow:
                type: number
                description: Share of 'shadow' test frames.
                default: 930
                minimum: 0
              noline:
                type: number
                description: Share of 'noline' test frames.
                default: 4067
                minimum: 0
              arrow:
                type: number
                description: Share of 'arrow' test frames.
                default: 890
                minimum: 0
              curve:
                type: number
                description: Share of 'curve' test frames.
                default: 422
                minimum: 0
              cross:
                type: number
                description: Share of 'cross' test frames.
                default: 3122
                minimum: 0
              night:
                type: number
                description: Share of 'night' test frames.
                default: 7029
                minimum: 0
