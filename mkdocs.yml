site_name: wbc
site_description: Unified variable-admittance control of collaborative arms
docs_dir: docs
site_dir: site
strict: true
nav:
  - Home: index.md
  - Frames and units: frames-and-units.md
  - Configuration: configuration.md
  - API reference: api.md
  - Design:
      - Conventions: conventions.md
      - Departures from the paper: departures.md
      - Equivalences: equivalences.md
      - Cooperative motion: cooperative.md
      - Safety model: safety_model.md
      - Contact estimation: estimation.md
      - MuJoCo plant: mujoco.md
      - ISO/TS 15066: iso15066.md
      - Collision experiments: collision.md
      - Contact cases and robustness: contact_cases.md
      - Compiled core: compiled_core.md
theme:
  name: mkdocs
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            show_if_no_docstring: false
            filters: ["!^_"]
