# The documentation site (mkdocs-material; `pip install -e '.[docs]'`, then `mkdocs serve` or
# `mkdocs build --strict`). tests/test_docs.py builds it with --strict, offline: no plugin that
# fetches (no social or privacy plugin), no Google Fonts (theme.font: false), no CDN assets.
site_name: shipsim
site_description: A distributed, deterministic simulator for autonomous-ship navigation on Eclipse Zenoh
docs_dir: docs
site_dir: site
exclude_docs: |
  gen/
theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
hooks:
  - docs/gen/hooks.py
plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen/build.py
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # build/docs-src/shipsim is the installed layout (shipsim.common = common/ ...), laid
          # out by docs/gen/hooks.py: the package-dir mapping hides common/ from griffe otherwise.
          paths: [build/docs-src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: false
            show_submodules: false
            members_order: source
            heading_level: 2
markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - footnotes
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
nav:
  - Home: index.md
  - Quick start: quickstart.md
  - Concepts:
      - Architecture: concepts/architecture.md
      - Components and composition: components.md
      - The lockstep protocol: concepts/lockstep.md
      - Frames and units: concepts/frames.md
      - Messages: concepts/messages.md
      - Key expressions: concepts/keys.md
  - How-to:
      - Write a scenario: howto/scenario.md
      - Add a planner: howto/planner.md
      - Add a vessel model: howto/vessel-model.md
      - Replace a service (hardware): howto/hardware.md
      - Connect from another language: howto/other-language.md
      - ROS 2: howto/ros2.md
      - Foxglove: howto/foxglove.md
      - Several hosts with Dask: howto/dask.md
      - The secure config: howto/secure.md
      - Gymnasium: howto/gym.md
  - Running:
      - shipsim run: run.md
      - Many runs (batch): batch.md
      - Launch files (up, status): launch.md
      - The recording and the report: recording.md
      - The view: view.md
  - Models and world:
      - Vessel models: models.md
      - The world and the LiDAR: world.md
      - Traffic, AIS, Imazu: traffic.md
  - Autonomy:
      - autonomy/index.md
      - The colreg planner: autonomy/colreg.md
      - The map planner: autonomy/map.md
      - Encounters and COLREG scores: autonomy/scores.md
      - Planners on the benchmark worlds: autonomy/benchmarks.md
  - Benchmarks: benchmarks.md
  - Reliability and security: security.md
  - Reference:
      - Command line: reference/cli.md
      - Key expressions: reference/keys.md
      - Messages and JSON Schemas: reference/messages.md
      - Scenario file format: reference/scenario.md
      - Exit status: reference/exit-status.md
      - Dependencies: dependencies.md
      - Python API: reference/api/index.md
# A link to a heading that does not exist (page.md#no-such-heading) is a warning, so --strict fails
# on it (mkdocs >= 1.6 reports it only as info otherwise).
validation:
  anchors: warn
