# This machine (2 cores): `.venv/bin/snakemake --profile profiles/local all`
# is the same as `make all` (`snakemake -j2 all`), plus the shell commands of the jobs (a run
# job's command lists each of its runs) and the log of a job that failed. The reasons why each
# job runs: add `--quiet host` (the workflow profile, profiles/default, leaves them out).
cores: 2
printshellcmds: true
rerun-incomplete: true
show-failed-logs: true
