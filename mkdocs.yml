# The documentation site: `pip install -e ".[docs]" && mkdocs build --strict`
# (into site/, git-ignored) or `mkdocs serve` to browse it while editing.
site_name: tsfmpc
site_description: Taylor-series fuzzy model predictive control for wheeled robots
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
markdown_extensions:
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting_started.md
  - Guides:
      - Theory: theory.md
      - Controllers: controllers.md
      - The fuzzy compensator: fuzzy.md
      - References: references.md
      - Simulation: simulation.md
      - Real robots: real_robot.md
      - The robot's loop, bags, python-control: robot_loop.md
      - Studies: robustness.md
      - Comparisons: comparison.md
      - Reproducing the paper: reproduction.md
      - MuJoCo physics robots: physics.md
  - Gallery: gallery.md
  - API reference:
      - tsfmpc: api/tsfmpc.md
      - Controllers: api/controllers.md
      - References: api/references.md
      - Simulation: api/simulation.md
      - Metrics: api/metrics.md
      - Plotting: api/plotting.md
      - Studies: api/studies.md
      - Fuzzy engine: api/fuzzy.md
      - Control loop, paths, bags: api/robot.md
      - Physics (MuJoCo): api/physics.md
  - Outputs:
      - Reproduction summary: results/summary.md
      - Table 1: results/table1.md
      - Table 1 over seeds: results/table1_seeds.md
      - Fig. 11 table: results/fig11_initial_poses.md
      - Basin study: studies/basin.md
      - Sampling study: studies/sampling.md
      - Noise study: studies/noise.md
      - Saturation study: studies/saturation.md
      - Mismatch study: studies/mismatch.md
      - Comparison: studies/compare.md
      - Every path: studies/paths.md
      - Physics study: studies/physics.md
      - Nav2 study: studies/nav2.md
