# Painters that also paint the source drive's vehicles (generator.occluders, beyond the paper; the
# study of docs/experiments.md, "Occluders"). Used on top of config/config.yaml:
#   snakemake --cores 2 results/metrics.json --configfile config/config.yaml config/occluders.yaml
# Each variant is the default painter conditioned on each training photo's occluder mask as well;
# each painting borrows one photo's vehicles, picked by its seed. The scenes, image selection, seeds
# and detector budget are ours': only the paintings differ. Two more painters: about 20 more minutes
# on 2 cores.
# Trained from generator seeds 0, 1 and 2, the lanes-only occluder painters transfer what the
# default painters do (0.65 against 0.65; docs/experiments.md, "Painter retrains").
generator_variants:
  occluders: {occluders: true}
  attributes_occluders: {condition: lanes_attributes, occluders: true}
experiments:
  ours_occluders: {train: synthetic, scenes: diverse, images: diverse, generator: occluders, seeds: [0]}
  ours_attributes_occluders: {train: synthetic, scenes: diverse, images: diverse, generator: attributes_occluders,
                              seeds: [0]}
