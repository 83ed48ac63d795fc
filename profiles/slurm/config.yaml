# Run the workflow on a SLURM cluster: snakemake --profile profiles/slurm results/metrics.json
# Needs `pip install snakemake-executor-plugin-slurm` and a shared file system (the slurm executor
# assumes one). Adjust partition and account names to your site.
executor: slurm
jobs: 100                 # jobs in the queue at once
latency-wait: 60          # seconds to wait for outputs to appear on the shared file system
retries: 2                # a failed job is resubmitted; memory below grows with each attempt
rerun-incomplete: true
show-failed-logs: true    # a failed job's log (its one-line reason) on the console
default-resources:
  slurm_partition: "cpu"  # your CPU partition
  slurm_account: "hdlane" # your account, if the site requires one
  mem_mb: 2000 * attempt
  runtime: 30             # minutes
set-resources:
  photos_chunk:           # rendering: CPU-bound, one core per shard
    mem_mb: 4000 * attempt
    runtime: 60
  scene_distance_block:   # N x N blocks at the paper's scale
    mem_mb: 8000 * attempt
  train_generator:        # GAN training on the GPU
    slurm_partition: "gpu"
    gpu: 1
    cpus_per_task: 8
    mem_mb: 16000 * attempt
    runtime: 480
  synthesize:             # candidate images, one scene chunk per job
    slurm_partition: "gpu"
    gpu: 1
    mem_mb: 8000 * attempt
  image_similarity:       # pairwise MS-SSIM of each scene's candidates
    mem_mb: 8000 * attempt
  paint_and_select:       # keep_candidates: selected - paint, score, select one chunk on the GPU
    slurm_partition: "gpu"
    gpu: 1
    mem_mb: 16000 * attempt
    runtime: 240
  train_detector:         # GPU training
    slurm_partition: "gpu"
    gpu: 1
    cpus_per_task: 8
    mem_mb: 16000 * attempt
    runtime: 240
  predict:
    slurm_partition: "gpu"
    gpu: 1
    mem_mb: 8000 * attempt
set-threads:
  train_generator: 8
  train_detector: 8
  predict: 4
