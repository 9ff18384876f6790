# The documentation site: `bash scripts/docs.sh OUT` builds it (warnings are errors).
site_name: antenna
site_description: A robotic sensing antenna's engine, digital twin and reproductions of the paper
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # Static analysis only: the compiled engine is read from its stubs (_engine.pyi), so
          # the site builds without building the engine.
          paths: [python]
          options:
            allow_inspection: false
            docstring_style: numpy
            docstring_options:
              # A compiled class's parameters are __new__'s, which griffe does not match with
              # the class's docstring; tests/test_docs.py checks them (numpydoc's PR01/PR02).
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            merge_init_into_class: true
            filters: ["!^_"]
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Notebooks: notebooks.md
  - Reproductions of the paper: reproductions.md
  - Beyond the paper: beyond-the-paper.md
  - Sweeps: sweeps.md
  - Bring-up: bringup.md
  - The digital twin: twin.md
  - The control system: control.md
  - On the robot: robot.md
  - Bad input, faults and fuzzing: robustness.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
  - API reference:
      - api/index.md
      - antenna: api/antenna.md
      - antenna._engine (compiled): api/engine.md
      - antenna.objects: api/objects.md
      - antenna.control: api/control.md
      - antenna.contact: api/contact.md
      - antenna.exploration: api/exploration.md
      - antenna.recognition: api/recognition.md
      - antenna.identification: api/identification.md
      - antenna.logs: api/logs.md
      - antenna.recording: api/recording.md
      - antenna.results: api/results.md
      - antenna.extras: api/extras.md
      - antenna.ipc: api/ipc.md
      - antenna.live: api/live.md
      - antenna.reproduce: api/reproduce.md
      - antenna.sweep: api/sweep.md
      - antenna.bringup: api/bringup.md
      - antenna.bench: api/bench.md
      - antenna.demo, move, plots: api/demo.md
