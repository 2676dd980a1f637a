site_name: Poppet workbench
site_description: Surrogate-model and reduced-order-modelling workbench for hydraulic poppet and relief valves
docs_dir: docs
site_dir: artifacts/site
strict: true
nav:
  - Home: index.md
  - Architecture: architecture.md
  - Physics: physics.md
  - Model: model.md
  - Outputs: outputs.md
  - Surrogates: surrogates.md
  - Design search: search.md
  - Spec: spec.md
  - Analyses and tools: analyses.md
  - Valve types: valves.md
  - Continuation: dynamics.md
  - Test rig: rig.md
  - Measurements: measurements.md
  - Calibration: calibration.md
  - Explorer: explorer.md
  - FMU export: fmu.md
  - Benchmarks: benchmarks.md
  - API reference: api.md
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
            heading_level: 2
            members_order: source
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  not_found: warn
