# make all  : set up the environment, then build every run, figure, table and report
# make test : set up the environment, then run the test suite (2 pytest-xdist workers); it changes
#             nothing outside the repository and its temporary folders: the Slurm test skips
# make test-fast : the same without the tests marked slow (pyproject.toml: each one or parametrized
#             family over about 1.5 s, e.g. the whole pipeline, Slurm, cold numba compiles)
# make test-slurm : the Slurm test, which installs slurm-wlm and munge (apt-get, root) if missing and
#             starts a private single-node Slurm, stopped again at its end (SPHCORE_SLURM_TESTS=1;
#             one Slurm per machine: it waits for /tmp/sphcore-slurm.lock)
# make quotes : rewrite the numbers quoted in README.md, docs/ and the captions from results/ (docs/quotes.md)
#
# Python 3.11, 3.12 or 3.13: the first of python3.11, python3.12, python3.13 that runs, or the one
# given, `make test PYTHON=python3.13`. The venv is built from that interpreter, and rebuilt when
# it was built from another; to keep one venv per interpreter, name it:
# `make test PYTHON=python3.13 VENV=.venv-3.13`. `make clean-venv` removes it.
PYTHON ?= $(shell for p in python3.11 python3.12 python3.13 python3; do $$p -c '' 2>/dev/null && { command -v $$p; break; }; done)
VENV ?= .venv
PY_VERSION := $(shell $(PYTHON) -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null)
STAMP := $(VENV)/.installed-$(PY_VERSION)
# the installer of the venv (not a dependency of sphcore: requirements.lock pins those): uv installs
# the lock's wheels in parallel and byte-compiles them (so that no process compiles a module, even
# where PYTHONDONTWRITEBYTECODE is set), 25 s against pip's 70 s from empty caches (docs/reliability.md);
# where uv cannot (it does not read pip's config, e.g. an index of its own), pip installs the lock
UV_VERSION := 0.13.8
UV_INSTALL = $(VENV)/bin/uv pip install --python $(VENV)/bin/python --compile-bytecode
NUMBA_CACHE := $${XDG_CACHE_HOME:-$$HOME/.cache}/sphcore/numba

.PHONY: venv all quotes test test-fast test-slurm clean clean-venv

venv: $(STAMP)

# The stamp is named by the interpreter's version and is newer than the lock and
# pyproject.toml once both are installed, so a second `make venv` does nothing.
$(STAMP): requirements.lock pyproject.toml
	@test -n "$(PY_VERSION)" || { echo "make: $(PYTHON) does not run; give PYTHON=python3.11, 3.12 or 3.13"; exit 2; }
	if [ -x $(VENV)/bin/python ] && [ "$$($(VENV)/bin/python -c 'import sys; print("%d.%d" % sys.version_info[:2])')" != "$(PY_VERSION)" ]; then \
		echo "$(VENV) was built from another Python: rebuilding it from $(PYTHON) ($(PY_VERSION))"; rm -rf $(VENV); fi
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	if $(VENV)/bin/pip install --quiet uv==$(UV_VERSION) && \
	   $(UV_INSTALL) -r requirements.lock && $(UV_INSTALL) -e . --no-deps; then :; else \
		echo "make: uv could not install the lock (uv does not read pip's config: an index only it names?); pip installs it"; \
		$(VENV)/bin/pip install -r requirements.lock && $(VENV)/bin/pip install -e . --no-deps; fi
	rm -f $(VENV)/.installed-*
	touch $@

all: venv
	$(VENV)/bin/snakemake -j2 all
	$(VENV)/bin/python -m sphcore.quotes --write

quotes: venv
	$(VENV)/bin/python -m sphcore.quotes --write

# two workers on the 2-core machine, each taking whole files (the pipeline tests share one build)
test: venv
	$(VENV)/bin/python -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder

test-fast: venv
	$(VENV)/bin/python -m pytest -q -n 2 -m "not slow"

test-slurm: venv
	SPHCORE_SLURM_TESTS=1 $$(command -v flock >/dev/null && echo flock /tmp/sphcore-slurm.lock) \
		$(VENV)/bin/python -m pytest -q tests/test_slurm.py

# Generated files only: the environment ($(VENV)) and committed results stay (every experiment's
# figures, tables and reports). numba's cache of sphcore goes too (every source state;
# `python -m sphcore clean-cache` does the same).
clean:
	rm -rf results/*/runs results/*/logs results/*/benchmarks results/*/provenance results/*/report.html
	rm -rf .snakemake .pytest_cache *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -exec rm -rf {} +
	rm -rf "$(NUMBA_CACHE)" "$${TMPDIR:-/tmp}/sphcore-numba-$$(id -u)"

clean-venv:
	rm -rf $(VENV)
