# Run the pipeline on a Slurm cluster with Snakemake's slurm executor plugin:
#
#   .venv/bin/pip install snakemake-executor-plugin-slurm   # once, on the login node
#   .venv/bin/snakemake --profile profiles/slurm all
#
# Every job is one sbatch submission; the login node only schedules. The
# working directory must be on a file system the compute nodes share (the
# plugin submits `snakemake` itself as the job, in the same .venv).
executor: slurm
jobs: 100                 # at most this many jobs queued or running at once
latency-wait: 60          # seconds to wait for outputs to appear on the shared file system
retries: 1                # resubmit a failed job once (node failures)
rerun-incomplete: true
printshellcmds: true
keep-going: true

default-resources:
  # slurm_partition: "compute"   # your partition (or set SBATCH_PARTITION)
  # slurm_account: "myproject"   # your account, if the cluster wants one
  runtime: 15             # minutes per job (the simulate rule asks for 60 for lagrangian runs)
  mem_mb: 2000
  cpus_per_task: 1

# threads per rule: the 1D runs are serial, a lagrangian run uses the
# config's lagrangian.threads (numba); figures and tables are serial
set-threads:
  fig06: 1
  fig07: 1
  fig08: 1
  fig09: 1
  fig10: 1
  fig11: 1
  fig12: 1
  fig13: 1
  fig14: 1
  fig15: 1
  fig16: 1
  fig17: 1
  laplacian_boundary: 1
  first_step_slip: 1
  slip_fits: 1

# resources per rule beyond the defaults, e.g. a longer limit for big lagrangian sweeps:
# set-resources:
#   simulate:
#     runtime: 120
