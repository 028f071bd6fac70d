"""The pipeline's faults on a copy of the session's tiny build (tests/workflow_build.py): a kill
of the whole pipeline, of one batch, Ctrl-C, a manifest cut short, a truncated run file, an
experiment reached through a link. Each leaves no half-written file and the next `all` completes."""
import os
import re
import signal
import subprocess
import time

import pytest
import yaml

from sphcore import io
from workflow_build import (CI_CONFIG, EXP, PLAN, ROOT, copy_committed, digests, job_counts, made_runs, output_of,
                            snakemake, snakemake_command, write_config)

pytestmark = pytest.mark.slow


def _all_until_its_first_run_is_written(workdir, name: str, timeout: float):
    """Start `snakemake all` (one job at a time) with the run files of job `name` deleted, and return
    (the process, those files) once the job's first file is written, the others still to come (or
    after `timeout` s); the process is killed if waiting fails."""
    job = PLAN.jobs()[name]
    victims = [workdir / p for p in job.runs]
    for path in victims:
        path.unlink()
    proc = subprocess.Popen(snakemake_command(workdir, "all", "-j1"), cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    deadline = time.time() + timeout
    try:
        for line in proc.stdout:  # wait until the job has started
            if job.describe() in line or time.time() > deadline:
                break
        while not any(p.exists() for p in victims) and time.time() < deadline:
            time.sleep(0.005)
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        raise
    return proc, victims


def test_killed_pipeline_completes_with_rerun_incomplete(built):
    """SIGKILL the whole snakemake process group while a run is in flight: no run file is left
    half-written, and `snakemake --unlock; snakemake all --rerun-incomplete` then completes."""
    workdir, _, _ = built
    # the seconds-long particle job of the claims report (4 runs, two readers), killed while in flight
    proc, victims = _all_until_its_first_run_is_written(workdir, "lagrangian_claims_lagrangian_particles_U0M", 120)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert not all(p.exists() for p in victims), "the job ended before the kill: nothing was in flight"
    for path in victims:  # none half-written: each is either absent or a complete, readable file
        if path.exists():
            io.read(path)
    # a SIGKILLed snakemake cannot remove its lock: --unlock first (docs/experiments.md, "After a kill")
    assert snakemake(workdir, "--unlock").returncode == 0
    done = snakemake(workdir, "all", "-j2", "--rerun-incomplete")
    assert done.returncode == 0, done.stderr[-3000:]
    assert all(p.exists() for p in victims)
    assert "Nothing to be done" in output_of(snakemake(workdir, "all", "-n"))


def test_a_killed_batch_keeps_the_runs_it_finished_and_only_the_others_are_made(built):
    """SIGKILL of the batch process alone (the job's shell is the batch: exec) once its first run
    file is written: Snakemake finds the job failed and keeps the files it wrote (the workflow
    profile's keep-incomplete: each is atomic and verified); the next dry run makes only the
    runs without a file, and `all` then completes."""
    import psutil

    workdir, _, _ = built
    proc, victims = _all_until_its_first_run_is_written(workdir, "lagrangian_claims_lagrangian_particles_U0M", 300)
    try:  # the job's 4 runs take seconds each
        batch = [c for c in psutil.Process(proc.pid).children(recursive=True) if "batch" in c.cmdline()]
        assert len(batch) == 1 and batch[0].ppid() == proc.pid, batch  # no shell between Snakemake and it
        batch[0].kill()
        output = proc.communicate(timeout=120)[0]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    kept = [p for p in victims if p.exists()]
    assert proc.returncode != 0 and kept and len(kept) < len(victims), output[-3000:]
    assert "Removing output files of failed job" not in output
    before = {p: p.read_bytes() for p in kept}
    for path in kept:
        io.read(path)
    dry = snakemake(workdir, "all", "-n", "-p")
    assert made_runs(output_of(dry)) == {str(p.relative_to(workdir)) for p in victims if p not in kept}, output_of(dry)[-3000:]
    done = snakemake(workdir, "all", "-j2")
    assert done.returncode == 0, done.stderr[-3000:]
    assert all(p.exists() for p in victims) and {p: p.read_bytes() for p in kept} == before
    assert not list((workdir / EXP).rglob("*.tmp"))
    assert "Nothing to be done" in output_of(snakemake(workdir, "all", "-n"))


def test_a_manifest_cut_short_stops_the_workflow_until_it_is_written_again(built):
    """Cut to half its rows, the manifest is refused in one line when the workflow is read (not
    'Nothing to be done', and open_runs leaves no run out silently); removed, `all` writes it again."""
    workdir, _, _ = built
    manifest = workdir / PLAN.manifest
    text = manifest.read_text()
    lines = text.splitlines()
    manifest.write_text("\n".join(lines[:len(lines) // 2]) + "\n")
    dry = snakemake(workdir, "all", "-n")
    assert dry.returncode != 0 and "Traceback" not in output_of(dry)
    assert f"{PLAN.manifest}: changed after it was written" in output_of(dry) and "remove it" in output_of(dry), output_of(dry)[-2000:]
    with pytest.raises(io.RunFileError, match="changed after it was written"):
        io.open_runs(workdir / EXP)
    manifest.unlink()
    done = snakemake(workdir, "all", "-j2")
    assert done.returncode == 0 and job_counts(output_of(done)) == {"manifest": 1, "all": 1}, output_of(done)[-2000:]
    assert manifest.read_text() == text
    assert "Nothing to be done" in output_of(snakemake(workdir, "all", "-n"))


def test_an_experiment_reached_through_a_link_is_refused_before_any_job(tmp_path):
    """results/mine -> paper and a config of experiment 'mine': one line, nothing written (the
    paper's committed files keep their bytes and times)."""
    copy_committed(ROOT / "results" / "paper", tmp_path / "results" / "paper")
    (tmp_path / "results" / "mine").symlink_to("paper")
    mine = yaml.safe_load(CI_CONFIG.read_text())
    mine["experiment"] = "mine"
    before = digests(tmp_path / "results")
    proc = snakemake(tmp_path, "fig06", "-j1", config=write_config(tmp_path, mine), timeout=300)
    assert proc.returncode != 0 and "Traceback" not in output_of(proc)
    assert "config error: experiment: results/mine is a symbolic link (to paper)" in output_of(proc), output_of(proc)[-2000:]
    assert digests(tmp_path / "results") == before and not (tmp_path / "results" / "paper" / "logs").exists()


def test_a_truncated_run_file_is_not_taken_as_up_to_date(built):
    """A damaged run file: `snakemake -n all` names it (one warning) and schedules its job and
    what reads it, and changes nothing (the file stays as it is); `all` then makes it again."""
    workdir, _, _ = built
    run = next(p for p, o in PLAN.origin.items() if o == ("couette", "continuous_U0M_h1-10"))  # one reader
    victim = workdir / run
    data = victim.read_bytes()
    victim.write_bytes(data[: len(data) // 2])
    before = digests(workdir / EXP)
    dry = snakemake(workdir, "all", "-n", "-p")
    assert dry.returncode == 0 and "sphcore: warning:" in output_of(dry) and "its job makes it again" in output_of(dry)
    job = PLAN.placement[run].job
    assert job_counts(output_of(dry)) == {f"runs_{job}": 1, "remake": 1, "couette": 1, "all": 1}
    assert made_runs(output_of(dry)) == {run}
    assert digests(workdir / EXP) == before  # a dry run changes nothing: no file renamed or written
    done = snakemake(workdir, "all", "-j2")
    assert done.returncode == 0, done.stderr[-2000:]
    io.read(victim)
    assert not list((workdir / EXP).rglob("*.corrupt")) and not (workdir / EXP / "runs/.remake").exists() or \
        not list((workdir / EXP / "runs/.remake").iterdir())
    assert "Nothing to be done" in output_of(snakemake(workdir, "all", "-n"))


def test_ctrl_c_in_snakemake_leaves_no_temporary_file(built):
    """SIGINT to the whole process group, as a terminal's Ctrl-C: every run job stops, and no
    run file is half-written nor any .NAME.nc.RANDOM.tmp left behind."""
    workdir, _, _ = built
    # two of the claims report's lagrangian run jobs (4 runs each, seconds long), which -j2 runs at once
    victims = sorted(workdir / p for j in PLAN.jobs().values()
                     if j.name in ("lagrangian_claims_lagrangian_particles_U0M", "lagrangian_claims_lagrangian_wcsph_U0M")
                     for p in j.runs)
    for path in victims:
        path.unlink()
    proc = subprocess.Popen(snakemake_command(workdir, "all", "-j2"), cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True,  # SIGINT at its default, as under a terminal
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    try:
        for line in proc.stdout:
            if re.search(r"runs_lagrangian_claims_lagrangian\w*: \d+ run", line) or time.time() > deadline:
                break
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)
        proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    assert not list((workdir / EXP).rglob("*.tmp")), list((workdir / EXP).rglob("*.tmp"))
    for path in victims:
        if path.exists():
            io.read(path)
    snakemake(workdir, "--unlock")
    done = snakemake(workdir, "all", "-j2", "--rerun-incomplete")
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Nothing to be done" in output_of(snakemake(workdir, "all", "-n"))
