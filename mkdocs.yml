site_name: esocbf-gym
site_description: ESO-based control barrier function safety filter for torque-controlled robot arms
repo_name: esocbf-gym
docs_dir: docs
# `mkdocs build --strict` runs in the tests (tests/test_docs.py): a broken link, a missing page or a
# missing API object fails CI.
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      accent: teal

# Fragments kept beside the results for the record; the pages below present their content.
exclude_docs: |
  hooks/
  results/**/README_section.md
  results/**/runs/
  results/learning/runs_rerun/

validation:
  nav:
    omitted_files: info
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: info
    unrecognized_links: info

hooks:
  - docs/hooks/doctest_blocks.py   # doctests in docstrings as code blocks

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.snippets:
      # the changelog page includes the repository's CHANGELOG.md; a missing file is an error
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            # the docstrings write "name : what it is (unit)"; a list reads better than a table of types
            docstring_section_style: list
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting_started.md
  - Concepts:
      - The extended state observer: eso.md
      - Error bounds: bounds.md
      - The barrier and the QP: barrier.md
      - "The certified mode: theorem and assumptions": certified.md
  - Guides:
      - Wrapping your own environment: wrapping.md
      - Defaults for any arm: any_arm.md
      - The core in your own control loop: core_loop.md
      - Training under the filter: training.md
      - "Learning results": learning.md
      - What the real Franka adds: realrobot.md
      - Whole-arm safety: whole_arm.md
  - Results:
      - Reproducing the paper: paper.md
      - Benchmarks: benchmarks.md
      - Reliability and the campaign: campaign.md
      - "The certified default: measurements": results/certified/README.md
      - Sweeps on Ray: sweeps.md
  - Troubleshooting: troubleshooting.md
  - API reference:
      - Overview: api/index.md
      - The filter: api/filter.md
      - Robot models: api/models.md
      - Environments: api/envs.md
      - Agents: api/agents.md
      - Adapters: api/adapters.md
  - Design notes: DESIGN.md
  - Changelog: changelog.md
