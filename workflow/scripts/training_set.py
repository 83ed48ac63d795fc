import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.detector.data import manifest_from_culane_list, manifest_from_source, manifest_from_synthetic

spec = snakemake.params.spec
if spec["train"] == "source":
    n = manifest_from_source(snakemake.input.photos, snakemake.input.frames, snakemake.output.manifest)
elif spec["train"] == "synthetic":
    n = manifest_from_synthetic(snakemake.input.scenes, list(snakemake.input.candidates), snakemake.input.get("selected"),
                                snakemake.input.frames, spec["scenes"], spec["images"], spec["K_image"], spec["seed"],
                                snakemake.output.manifest)
else:
    root = snakemake.input.root
    lst = f"{root}/list/train_gt.txt" if spec["kind"] == "culane" else f"{root}/train_gt.txt"
    n = manifest_from_culane_list(root, lst, snakemake.output.manifest)
print(f"{n} training images")
