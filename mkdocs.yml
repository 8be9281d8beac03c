site_name: sensorsched
site_description: Sensor scheduling for persistent monitoring
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - User guide: user-guide.md
  - Spec reference: spec-reference.md
  - Plugin guide: plugin-guide.md
  - API reference: api.md
  - Methods:
      - Greedy Knockdown: knockdown.md
      - Baselines: baselines.md
      - Paper reproduction: paper-reproduction.md
      - Acceleration limits: acceleration.md
      - Turns and jerk: turns.md
      - Teams: teams.md
      - Process models: process-models.md
      - Faults and feedback: faults.md
      - A flight in a multirotor simulator: flight.md
  - Reliability: reliability.md
  - Architecture (contributors): architecture.md
exclude_docs: |
  scripts/
  examples/
markdown_extensions:
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src, plugins]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            heading_level: 2
            show_if_no_docstring: false
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
validation:
  omitted_files: warn
  absolute_links: info
  unrecognized_links: info
  anchors: info
  links:
    not_found: warn
