# Run the pipeline on a Slurm cluster with Snakemake's slurm executor plugin (docs/pipeline.md,
# "On a Slurm cluster", says how to keep Snakemake alive on the login node, what the sweep costs
# and where numba's cache goes):
#
#   make venv                                          # once, on the login node
#   .venv/bin/snakemake --profile profiles/slurm all
#
# The plugin is pinned in requirements.txt (snakemake-executor-plugin-slurm 2.8.0, with
# its jobstep plugin 0.6.1 in requirements.lock), so `make venv` installs it. The login
# node only schedules; the working directory must be on a file system the compute nodes
# share (each Slurm job runs `snakemake` itself, from the same .venv).
#
# What you set for your cluster (here or on the command line):
#   - the node size: `cores` below, the CPUs of one node of your partition (`sinfo -o "%P %c %m"`).
#     A group job (below) runs at most this many of its members side by side and asks for at most
#     this many CPUs, and its memory is at most cores x its largest member's mem_mb. Without it a
#     group of 20 one-CPU jobs asks for 20 CPUs and pends forever on a smaller node
#     (PartitionConfig). 2 fits any node; set your nodes' count to use them fully.
#   - partition: default-resources slurm_partition below (else the cluster's default)
#   - account:   default-resources slurm_account, if the cluster wants one
#   - runtime (minutes) and mem_mb: every run job asks for its own, from the estimate of its
#     runs (sphcore.pipeline.Job: twice the estimated seconds plus 5 min; 1.5 times the largest
#     estimated memory, at least 1000 MB); the defaults below are for the figures and tables;
#     per rule in set-resources
#   - CPUs: a job asks for --cpus-per-task = its threads (a particle run 2, the rest 1).
#     Do not put cpus_per_task in default-resources: it would override every rule's.
#   - how many run jobs share one Slurm job: group-components below. The light run
#     jobs all carry the group `runs` (each job is already several runs in one
#     process), the products the group `products`.
# tests/test_slurm.py runs the tiny config through this profile on a single-node test
# cluster (tests/slurm/cluster.sh), with the options of a cluster without accounting.
cores: 2                  # the CPUs of one compute node (see above)
executor: slurm
jobs: 100                 # at most this many Slurm jobs queued or running at once
latency-wait: 60          # seconds to wait for outputs to appear on the shared file system
retries: 1                # resubmit a failed job once (node failures)
rerun-incomplete: true
keep-going: true
group-components:
  - runs=20               # 20 light run jobs per Slurm job
  - products=10

# A cluster without Slurm accounting (no slurmdbd; `sacct` says "Slurm accounting storage
# is disabled"): uncomment these. The plugin reads job states with sacct whenever sacct
# is installed, and would never see a job finish. squeue sees finished jobs for the
# cluster's MinJobAge (`scontrol show config | grep MinJobAge`), which must be at least
# 3x slurm-init-seconds-before-status-checks (default 40 s; MinJobAge's default 300 s is
# enough). slurm-no-account is a no-op in plugin 2.8.0 (it warns once that it cannot
# guess an account and submits without -A).
# slurm-status-command: squeue
# slurm-no-account: true
# slurm-init-seconds-before-status-checks: 40
# slurm-keep-successful-logs: true              # keep .snakemake/slurm_logs/*/<jobid>.log

default-resources:
  # slurm_partition: "compute"   # your partition (else the cluster's default partition)
  # slurm_account: "myproject"   # your account, if the cluster wants one
  runtime: 15             # minutes per job (figures, tables, reports)
  mem_mb: 2000            # MB per job

# resources per rule beyond these, e.g. a longer limit for one report:
# set-resources:
#   tak_question:
#     runtime: 60
