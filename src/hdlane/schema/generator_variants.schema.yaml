# The 'generator_variants' section of the hdlane config; config.schema.yaml refers to it and holds its default.
# The schema is under $defs, not at the file's root: jsonschema validates a subschema that names its
# own draft ($schema) with that draft's plain validator, which would drop the default-filling of
# Snakemake's validate for the section; the root names the draft so the file reads as a schema.
# A variant's keys are the generator section's and are not declared again here: the library checks
# each variant as the generator block with its keys changed (hdlane.config.check_generator_variants),
# against generator.schema.yaml. (Referring to that schema here would fill every generator default
# into each variant, overriding the user's own generator keys.)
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
      x-keys-of: generator  # closed by hdlane.config.check_generator_variants, not by this schema
      description: 'One generator variant: any keys of the generator section, with the ranges given there (checked
        on the generator block with these keys changed); a key left out or null is the generator''s.'
      default: {}
