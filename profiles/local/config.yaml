# This machine (2 cores): `.venv/bin/snakemake --profile profiles/local all`
# is the same as `make all` (`snakemake -j2 all`), plus the shell commands and
# a summary of why each job runs.
cores: 2
printshellcmds: true
rerun-incomplete: true
show-failed-logs: true
