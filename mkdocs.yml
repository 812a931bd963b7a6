# The documentation site: `make docs` (mkdocs build --strict) writes it to site/.
site_name: mmpc
site_description: Control of mobile manipulators on Pinocchio
repo_url: https://github.com/mmpc/mmpc
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - Tutorials:
      - Quickstart: tutorials/quickstart.md
      - Bring your own robot: tutorials/own_robot.md
      - Your own controller: tutorials/own_controller.md
      - Your own task and base: tutorials/own_task_base.md
      - Tuning: tutorials/tuning.md
      - Robustness: tutorials/robustness.md
      - Rendering: tutorials/rendering.md
      - Examples: tutorials/examples.md
  - Reference:
      - The mmpc command: cli.md
      - Spec keys: specs.md
      - Errors: errors.md
      - API:
          - mmpc: api/mmpc.md
          - mmpc.control: api/control.md
          - mmpc.sim: api/sim.md
          - mmpc.plan: api/plan.md
          - mmpc.tune: api/tune.md
          - mmpc.viz: api/viz.md
          - mmpc.base: api/base.md
          - mmpc.scene: api/scene.md
          - mmpc.support: api/support.md
  - The thesis:
      - Reproduction: reproduction.md
      - Errata: errata.md
      - Beyond the thesis: beyond.md
      - Near the physical limit: near_limit.md
      - Robustness study: robustness.md
  - The scene: scene.md
  - Sim to sim (MuJoCo): sim_to_sim.md
  - Performance: performance.md
  - Design: design.md

hooks:
  - tools/mkdocs_hooks.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
  - pymdownx.superfences
  - pymdownx.snippets:  # --8<-- "examples/NN_name.py": the pages show the scripts the suite runs
      base_path: ["."]
      check_paths: true
  - pymdownx.highlight
  - pymdownx.arithmatex:
      generic: true

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: true
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            heading_level: 2

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
