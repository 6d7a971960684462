site_name: phri
site_description: >-
  Sensorless collision detection, contact force and point estimation, and reaction for planar
  robot arms, with a pymunk simulation of the arm and a person touching it.
docs_dir: docs
site_dir: site
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Install: install.md
  - Real robot data: real-data.md
  - ROS bags: ros.md
  - From C and C++: embedding-c.md
  - The math:
      - Conventions: conventions.md
      - Dynamics: dynamics.md
      - Residuals: residuals.md
      - Detection and isolation: detection.md
      - Reaction: reaction.md
      - Contact estimation: contact-estimation.md
      - Identification: identification.md
      - Where phri departs from the paper: paper-differences.md
  - The simulated world:
      - World and sensors: simulation.md
      - Threshold calibration: calibration.md
  - Errors, limits and guarantees: errors.md
  - For maintainers:
      - Design decisions: design-notes.md
      - Core architecture: core-architecture.md
      - Performance: performance.md
  - API reference:
      - api/index.md
      - The model: api/model.md
      - Controller and detection: api/controller.md
      - Contact estimation: api/estimation.md
      - Reaction and stability: api/reaction.md
      - Errors and limits: api/errors.md
      - Simulation and experiments: api/simulation.md
      - Calibration and replay: api/calibration-replay.md
      - Analysis and I/O: api/analysis-io.md
      - Safety: api/safety.md
      - Report and command line: api/report-cli.md
markdown_extensions:
  - admonition
  - attr_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
hooks:
  - tools/mkdocs_links.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            # The compiled core is read from its stub (the docstrings' one source), not inspected.
            allow_inspection: false
            extensions:
              - tools/griffe_new_as_init.py:NewAsInit
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            filters: ["!^_"]
