"""The `numba_warmup` rule: `python -m sphcore warmup` once, before any parallel run."""
import subprocess
import sys
from pathlib import Path

sm = snakemake  # noqa: F821  (injected by Snakemake)
cmd = [sys.executable, "-m", "sphcore", "warmup"]
with open(sm.log[0], "w") as log:
    status = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT)
if status:
    sys.exit(f"sphcore warmup exited with status {status}; see {sm.log[0]}")
Path(sm.output[0]).write_text(f"{' '.join(cmd)}: done for sphcore sources {sm.params.source}\n")
