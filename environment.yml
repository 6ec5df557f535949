# Conda environment for students and teachers: everything (the core, the extras lessons, dev,
# grade and bench of pyproject.toml):
#   conda env create -f environment.yml && conda activate animlib && jupyter lab notebooks/00_index.ipynb
# Keep it in step with pyproject.toml: tests/test_environment.py fails when the two drift apart
# (same packages, same lower bounds). pyvista[jupyter] is listed as pyvista plus its jupyter extra's
# packages; what conda-forge lacks comes from PyPI in the pip section.
name: animlib
channels:
  - conda-forge
dependencies:
  - python>=3.10
  - pip
  - numpy>=1.24
  - scipy>=1.11
  - pygltflib>=1.16
  # lessons
  - matplotlib>=3.7
  - pyvista>=0.43
  - trame
  - trame-vtk
  - trame-vuetify
  - ipywidgets>=8
  - ipympl>=0.9
  - jupyterlab>=4
  - nbval>=0.11
  - nbformat>=5.9
  - nbconvert>=7
  - nbclient>=0.8
  - sympy>=1.12
  - latex2mathml>=3.77
  # dev
  - pytest>=8
  - hypothesis>=6.90
  - ruff>=0.4
  - pyyaml>=6
  - playwright>=1.40
  - pytest-xdist>=3.5
  - setuptools>=77
  # grade
  - cloudpickle>=3
  - dask>=2024.1
  - distributed               # dask[distributed] on PyPI
  # bench
  - quaternion>=2023.0        # numpy-quaternion on PyPI
  - pytransform3d>=3.4
  - pip:
      - splines>=0.3
      - ikpy>=3.3
      - bvhio>=1.0
      - libigl>=2.5
      - -e .
