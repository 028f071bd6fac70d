# The software of every rule with `snakemake --sdm conda`: the Snakefile then calls
# this environment's python in every shell command (sphcore itself comes from the
# checkout, on PYTHONPATH). The reference environment is .venv from
# requirements.lock (`make venv`); these are the direct pins of requirements.txt
# (tests/test_workflow.py keeps them equal).
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - numpy==2.4.6
      - scipy==1.17.1
      - numba==0.68.1
      - xarray==2026.9.0
      - netCDF4==1.7.5.1.post1
      - snakemake==9.27.1
      - matplotlib==3.11.2
      - pytest==9.2.0
      - pytest-xdist==3.8.0
      - PyYAML==6.0.4
      - jsonschema==4.26.0
      - psutil==7.2.2
      - snakemake-executor-plugin-slurm==2.8.0
