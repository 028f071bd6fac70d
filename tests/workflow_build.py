"""The tiny config's whole pipeline, built once per test session and shared by the files that read it.

`snakemake -j2 all` on tests/config.ci.yaml (experiment "ci") runs once in a folder of the session's
temporary root, under a file lock, so that pytest-xdist's workers share it: the first worker to ask
builds it (the others wait; the build keeps both cores busy), and each test module then works on a
copy of its own (`copy_of_build`), which it may change (delete a run, kill a rerun) without racing
another module. What the build cost and printed is saved beside it, for every worker.
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import yaml

from sphcore import io, pipeline

ROOT = Path(__file__).resolve().parents[1]
CI_CONFIG = ROOT / "tests" / "config.ci.yaml"
DAG_TIMEOUT_S = 1800  # guards against a hang only
CFG = yaml.safe_load(CI_CONFIG.read_text())
PLAN = pipeline.load(CFG)
EXP = PLAN.root  # results/ci


def snakemake_command(workdir, *args, config=CI_CONFIG, snakefile=ROOT / "Snakefile", replace=True) -> list:
    """The command line of snakemake on `workdir` (the config last: --configfile takes several
    values); `replace`: the config is complete in itself (--replace-workflow-config), not an
    override of config.yaml."""
    cmd = [sys.executable, "-m", "snakemake", *args, "--snakefile", str(snakefile), "--directory", str(workdir)]
    if config is not None:
        cmd += [*(["--replace-workflow-config"] if replace else []), "--configfile", str(config)]
    return cmd


def snakemake(workdir, *args, timeout=DAG_TIMEOUT_S, **options):
    """Run `snakemake_command(workdir, *args, **options)` to its end, its output captured."""
    return subprocess.run(snakemake_command(workdir, *args, **options), cwd=workdir, capture_output=True, text=True,
                          timeout=timeout)


def output_of(proc) -> str:
    return proc.stdout + proc.stderr


def job_counts(output: str) -> dict:
    """{rule: count} from the 'Job stats' table of a (dry-)run; {} when nothing is to be done."""
    counts = {}
    lines = output.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("Job stats"):
            for row in lines[i + 3:]:
                parts = row.split()
                if len(parts) != 2 or parts[0] == "total":
                    break
                counts[parts[0]] = int(parts[1])
            break
    return counts


def made_runs(output: str) -> set:
    """The run files the run jobs of a dry run with --printshellcmds would write (their --out)."""
    return set(re.findall(r"--out=(\S+?\.nc)\b", output))


def write_config(folder: Path, cfg: dict, name="edited.yaml") -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(cfg))
    return path


#: what the pipeline makes in an experiment's folder beside its committed products (.gitignore's
#: results/*/NAME lines): left out when a test copies the committed results, whatever `make all` made
GENERATED = [line.split("/", 2)[2].rstrip("/") for line in (ROOT / ".gitignore").read_text().splitlines()
             if line.startswith("results/*/")]


def copy_committed(experiment: Path, to: Path, ignore=lambda folder, names: []) -> None:
    """Copy an experiment's committed products (its figures, tables and reports) to `to`: not the
    runs, logs, benchmarks or provenance a pipeline made there (GENERATED); `ignore` as copytree's."""
    shutil.copytree(experiment, to, dirs_exist_ok=True, ignore=lambda folder, names: [
        *ignore(folder, names), *(n for n in names if Path(folder) == experiment and n in GENERATED)])


def digests(folder: Path) -> dict:
    """{path: (SHA-256, mtime)} of every file under `folder` but the verification records (a cache
    that any look may write, docs/data.md)."""
    return {p: (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns) for p in folder.rglob("*")
            if p.is_file() and p.name != io.RECORD}


def _children_cpu() -> float:
    """User + system CPU seconds of the finished child processes (and theirs) of this process."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def shared_build(session_root: Path) -> tuple[Path, dict, str]:
    """(the built working folder, its cost, what snakemake printed), built once under `session_root`
    (the root every xdist worker of the session shares); a failed build fails every reader with
    snakemake's own words, and is not tried again."""
    folder, record = session_root / "ci-build", session_root / "ci-build.json"
    with open(session_root / "ci-build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes, also if this process dies
        if not record.exists():
            folder.mkdir()
            t0, cpu0, load = time.perf_counter(), _children_cpu(), os.getloadavg()[0]
            proc = snakemake(folder, "all", "-j2")
            record.write_text(json.dumps({
                "returncode": proc.returncode, "output": output_of(proc), "stderr": proc.stderr[-4000:],
                "cost": {"wall_s": time.perf_counter() - t0, "cpu_s": _children_cpu() - cpu0, "load_before": load,
                         "load_after": os.getloadavg()[0]}}))
    made = json.loads(record.read_text())
    assert made["returncode"] == 0, made["stderr"]
    return folder, made["cost"], made["output"]


def copy_of_build(build: tuple[Path, dict, str], to: Path) -> tuple[Path, dict, str]:
    """The shared build copied to `to` (times kept, so Snakemake sees what it built), for one module
    to change as it likes."""
    folder, cost, output = build
    shutil.copytree(folder, to, symlinks=True, copy_function=shutil.copy2)
    return to, cost, output
