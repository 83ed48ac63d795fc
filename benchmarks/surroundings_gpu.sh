#!/usr/bin/env bash
# The surroundings stage on one GPU (issue 36), as one prepared script: all-pairs MS-SSIM at the
# paper's 768 x 256 (both hdlane paths and pytorch_msssim, one pair per call, on the same GPU), then
# 50 scenes x 100 candidates with the GPU config's generator (untrained: times, not PNG sizes),
# both MS-SSIM paths and both keep modes. RUN_DIR holds a finished run's results/ (its scene table
# and masks; any config's, the masks are resized to the generator's size).
#
#   bash benchmarks/surroundings_gpu.sh RUN_DIR [SCENES]
set -euo pipefail
run_dir=${1:?usage: surroundings_gpu.sh RUN_DIR [SCENES]}
scenes=${2:-50}
here=$(cd "$(dirname "$0")" && pwd)
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
python "$here/ms_ssim_pairs.py" --device cuda --reference-pairs 500
python "$here/surroundings_scale.py" "$run_dir" --config "$here/../config/gpu.yaml" --scenes "$scenes" \
    --candidates 100 --device cuda --ms-ssim-device cuda --threads 4 | grep -v '^scene '
