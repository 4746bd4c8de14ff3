# Read the Docs: build the Sphinx site in docs/ (the gallery's examples run during the build)
version: 2

build:
  os: ubuntu-24.04
  tools:
    python: "3.11"
  apt_packages:       # gmsh's wheel links against these
    - libglu1-mesa
    - libxcursor1
    - libxft2
    - libxinerama1
  jobs:
    pre_build:
      - python -c "import femfib; print(femfib.__file__)"

python:
  install:
    - method: pip
      path: .
      extra_requirements:
        - docs

sphinx:
  configuration: docs/conf.py
  fail_on_warning: true
