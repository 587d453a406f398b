site_name: sine_jax
site_description: JAX-vectorised multi-robot path planning — SINE's ant colony with an MST / Christofides prior, its baselines, and sine+
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false            # no web fonts: the build and the site work offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

exclude_docs: |
  benchmarks/summary.md

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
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
            docstring_style: google
            docstring_options:
              warn_missing_types: false    # types live in the signatures, not the docstrings
              warn_unknown_params: false   # "a, b: …" documents two parameters in one entry
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - Problems: problems.md
      - Solving: solving.md
      - The trade-off front: front.md
      - Command line, plots, notebooks: cli.md
      - Reliability: reliability.md
  - The algorithms:
      - SINE: sine.md
      - Baselines: baselines.md
      - sine+: sine-plus.md
      - On the device: implementation.md
  - The model: model.md
  - API reference: api.md
  - Benchmarks:
      - Summary: benchmarks/index.md
      - Tables: benchmarks/tables.md
      - Notes: benchmarks/notes.md
  - Experiments: experiments.md
  - Architecture: architecture.md
  - History: history.md
