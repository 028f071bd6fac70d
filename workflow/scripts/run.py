"""One run of the `simulate` rule: `python -m sphcore run ... --threads N --out FILE` (SPEC 9).

The command line and everything the run prints go to the rule's log; a failed
run fails the job (the CLI writes no file then).
"""
import os
import shlex
import subprocess
import sys

sm = snakemake  # noqa: F821  (injected by Snakemake)
cmd = [sys.executable, "-m", "sphcore", "run", *sm.params.args, f"--threads={sm.threads}",
       f"--out={sm.output.nc}"]
with open(sm.log[0], "w") as log:
    log.write(f"$ {shlex.join(cmd)}\n")
    log.flush()
    status = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT,
                             env=dict(os.environ, NUMBA_NUM_THREADS=str(max(1, sm.threads))))
if status:
    sys.exit(f"sphcore run exited with status {status}; see {sm.log[0]}")
