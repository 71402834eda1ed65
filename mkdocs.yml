site_name: planecal
site_description: Virtual whole-body geometric calibration campaigns of the TALOS humanoid with a single plane
docs_dir: docs
site_dir: site
strict: true
validation:
  links:
    anchors: warn       # a link to a missing heading fails the strict build
    unrecognized_links: warn
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/api_tree.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      base_path: ["."]      # the repository root: run mkdocs from there (docs/changelog.md includes CHANGELOG.md)
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [build/api_src]   # laid out by docs/hooks/api_tree.py
          options:
            docstring_style: google
            docstring_options:          # the docstrings are prose first: no warnings on their form
              warn_missing_types: false
              warn_unknown_params: false
              warnings: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_submodules: false
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2

nav:
  - Home: index.md
  - Usage: usage.md
  - Replay of real designs: replay.md
  - Architecture: architecture.md
  - Conventions: conventions.md
  - Results:
      - Campaigns: results/campaigns.md
      - Layout refactor check: results/layout-check.md
      - Fidelity to the real TALOS: results/fidelity.md
      - Contacts in MuJoCo: results/contacts.md
      - Candidate pool and certified motions: results/candidates.md
      - The motion certificate's cost: results/candidates-speed.md
      - Posture selection (IROC, DETMAX, random): results/selection.md
      - Identifiability and calibration core: results/identifiability.md
      - More planes (identifiability per plane set): results/planes.md
      - Identification, NEES and the covariance bootstrap: results/covariance.md
      - Hip flexibility (elastic model): results/elastic.md
      - Real TALOS logs: results/real-logs.md
      - Real logs, what else they identify: results/real-logs-loads.md
      - Seeds study: results/seeds.md
      - Playability on unseen seeds: results/playability.md
      - Noise study: results/noise.md
      - Timings and benchmarks: results/timings.md
      - Speed (issue 27): results/speed.md
      - Test suite: results/test-suite.md
  - API reference:
      - planecal: reference/planecal.md
      - planecal.models: reference/models.md
      - planecal.calib: reference/calib.md
      - planecal.sim: reference/sim.md
  - Changelog: changelog.md
