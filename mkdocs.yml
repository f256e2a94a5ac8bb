site_name: pathbench
site_description: A reproducible benchmark of path-tracking controllers for Ackermann-steered vehicles
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy, toc.follow]
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Bench your own tracker: tutorial.md
  - Guides:
      - Campaigns and reports: campaigns.md
      - Tuning and comparison studies: tuning.md
      - Speed control: longitudinal.md
      - Robustness: robustness.md
      - Linear analysis: analysis.md
      - Scoring recorded drives: scoring.md
  - Models, trackers and metrics: models.md
  - What the benchmark finds: findings.md
  - Speed: speed.md
  - Reference:
      - Command line: reference/cli.md
      - Campaign YAML: reference/campaign.md
      - Study YAML: reference/study.md
      - Python API: reference/api.md
  - Design: design.md
  - Development: development.md
markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
  - pymdownx.arithmatex:
      generic: true
extra_javascript:
  - javascripts/mathjax.js
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            heading_level: 2
