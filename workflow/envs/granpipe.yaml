# Runtime of every rule under `snakemake --use-conda`: python and granpipe's
# dependencies (pyproject.toml [project] dependencies, with conda-forge's
# names; tests/test_workflow_module.py checks that the two agree), except
# Snakemake, which runs the workflow and is not imported by the scripts.
# granpipe itself is installed from the working tree by the post-deploy
# script, with --no-deps because every dependency is here.
# The supported install is pip into a venv (README); conda cannot be reached
# from the machines this project is tested on, so no test runs --use-conda.
channels:
  - conda-forge
dependencies:
  - python >=3.11
  - numpy >=1.26,<3
  - numba >=0.59,<1
  - xarray >=2024.1
  - netcdf4 >=1.6,<2
  - matplotlib-base >=3.8,<4
  - pyyaml >=6,<7
  - jsonschema >=4.17,<5
  - ruptures >=1.1.9,<2
  - imageio-ffmpeg >=0.5,<1
  - pip
  - setuptools >=68
