# Runtime of every rule: granpipe's dependencies (pyproject.toml); the
# post-deploy script installs granpipe itself from the working tree.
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
  - pip
  - setuptools >=68
