site_name: rail-abs
site_description: An open, ROS 2-native test bench for railway wheel slide protection
docs_dir: docs
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - toc.follow
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scenarios and runs: scenarios.md
  - The model: model.md
  - Controllers: controllers.md
  - The test programme: wsp_test.md
  - Sweeps: sweeps.md
  - Bags and their analysis: analysis.md
  - Live view and Foxglove: live-view.md
  - ROS reference: ros.md
  - What happens when things go wrong: failures.md
  - Benchmarks: benchmarks.md
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
exclude_docs: |
  foxglove/
