site_name: localmotion
site_description: >-
  Geometric path-tracking controllers (pure pursuit and relatives) with a plugin registry,
  validated configs, simulation backends and a benchmark.
docs_dir: docs
strict: true

theme:
  name: material
  font: false   # the system's fonts: a page loads nothing from the network
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle:
        icon: material/weather-night
        name: Dark mode
    - scheme: slate
      toggle:
        icon: material/weather-sunny
        name: Light mode

# Every check a reader would notice is a warning, and `strict` turns warnings into errors:
# a dead link, a dead anchor or a page left out of the navigation fails the build.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

exclude_docs: |
  hooks.py
  figures/*.py
  __pycache__/

# Build-time generation: configuration, CLI and log-column references come from the code.
hooks:
  - docs/hooks.py

nav:
  - Home: index.md
  - Getting started:
      - Quick start: quickstart.md
      - Concepts: concepts.md
      - Vehicles: vehicles.md
  - Theory: theory.md
  - Controllers: controllers.md
  - Backends:
      - Kinematic: backends/kinematic.md
      - SUMO: backends/sumo.md
      - highway-env: backends/highway.md
  - Benchmarks: benchmarks.md
  - Tuning: tuning.md
  - Architecture: architecture.md
  - "Tutorial: a controller plugin": tutorial.md
  - Reference:
      - Command line: reference/cli.md
      - Configuration: reference/configuration.md
      - Output files: reference/outputs.md
      - Plugin hooks: reference/hooks.md
      - Python API:
          - Geometry: reference/api/geometry.md
          - Control: reference/api/control.md
          - Plugins: reference/api/plugins.md
          - Configuration loading: reference/api/config.md
          - Backends: reference/api/backends.md
          - Running episodes: reference/api/run.md
          - Benchmarks: reference/api/sweep.md
          - Testing plugins: reference/api/testing.md
  - About these docs: about-docs.md

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [".", "plugins"]
          options:
            docstring_style: google
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_bases: true
            members_order: source
            filters: ["!^_"]
            separate_signature: true
            show_signature_annotations: true
            heading_level: 2
            merge_init_into_class: true

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.arithmatex:
      generic: true

# Formulas are rendered to MathML by docs/hooks.py when the site is built: no script, no CDN.
extra_css:
  - stylesheets/extra.css
