site_name: cohydra
site_description: >-
  Co-operating hydraulic manipulators carrying one rigid object: a Rust-accelerated
  simulator with coordinated controllers.
docs_dir: docs
site_dir: site
strict: true

# Broken links and anchors are warnings, so `strict: true` fails the build on them.
validation:
  omitted_files: warn
  not_found: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

# the griffe extension of the API reference (mkdocstrings below) is not a page
exclude_docs: |
  /_ext/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.suggest
    - search.highlight
    - content.code.copy
  palette:
    - media: "(prefers-color-scheme: light)"
      scheme: default
      toggle:
        icon: material/brightness-7
        name: Switch to dark mode
    - media: "(prefers-color-scheme: dark)"
      scheme: slate
      toggle:
        icon: material/brightness-4
        name: Switch to light mode

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            extensions:
              - docs/_ext/sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            show_signature_annotations: true
            filters: public
            members_order: source
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 1
            merge_init_into_class: true
            show_if_no_docstring: true

# The pages write their mathematics in Unicode (no TeX), so no arithmatex.
markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences

nav:
  - Home: index.md
  - User guide:
      - Installation: guide/install.md
      - Running scenarios: guide/run.md
      - Scenario files: guide/scenarios.md
      - Your own controllers: guide/own_controllers.md
      - The test rig: guide/rig.md
      - FMI export: guide/fmu.md
      - Monte-Carlo studies: montecarlo.md
  - The model: model.md
  - Controllers: controllers.md
  - python-control: control.md
  - Reproduction report: reproduction.md
  - Performance: performance.md
  - Architecture: architecture.md
  - API reference:
      - cohydra: api/cohydra.md
      - cohydra.scenario: api/scenario.md
      - cohydra.result: api/result.md
      - cohydra.simulate: api/simulate.md
      - cohydra.plant: api/plant.md
      - cohydra.config: api/config.md
      - cohydra.linearize: api/linearize.md
      - cohydra.montecarlo: api/montecarlo.md
      - cohydra.fmu: api/fmu.md
      - cohydra.animate: api/animate.md
      - cohydra.rig: api/rig.md
      - cohydra.errors: api/errors.md
      - cohydra.cancel: api/cancel.md
