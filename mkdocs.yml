# The documentation site: `pip install -e ".[docs]" && mkdocs serve` (README: Documentation);
# .ci/run builds it with `mkdocs build --strict` (a broken link or reference fails CI).
site_name: policy-search-gym
site_description: Classic control tasks as Gymnasium environments and black-box policy-search baselines.
docs_dir: docs
strict: true
exclude_docs: |
  griffe_roles.py
  results/**/*.jsonl.gz

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy

markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:  # docs/changelog.md includes the root CHANGELOG.md
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            extensions:
              - docs/griffe_roles.py  # Sphinx roles in docstrings -> links
            docstring_style: google
            members_order: source
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            show_if_no_docstring: false

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Tasks:
      - Overview: envs.md
      - Pendulum: tasks/pendulum.md
      - CartPole: tasks/cartpole.md
      - ShipSteering: tasks/ship_steering.md
      - Segway: tasks/segway.md
      - LQR: tasks/lqr.md
  - Solvers: solvers.md
  - Extending: extending.md
  - Leaderboard:
      - The leaderboard's code: leaderboard.md
      - Full run: results/README.md
      - "Full run: report": results/leaderboard.md
      - Confirmation seeds: results/confirm/README.md
      - "Confirmation seeds: report": results/confirm/leaderboard.md
      - Tuned run: results/tuned/README.md
      - "Tuned run: report": results/tuned/leaderboard.md
      - "Tuned run: tuning": results/tuned/tuning.md
      - CRN run: results/crn/README.md
      - "CRN run: report": results/crn/leaderboard.md
      - ARS next to the full run: results/ars/README.md
      - "ARS: report": results/ars/leaderboard.md
      - "Policy classes": results/policies/README.md
      - "Policy classes: rbf report": results/policies/rbf/leaderboard.md
      - "Policy classes: mlp report": results/policies/mlp/leaderboard.md
      - "Nevergrad": results/nevergrad/README.md
      - "Nevergrad: report": results/nevergrad/leaderboard.md
      - "Multi-start CRN": results/crn-starts/README.md
      - "Multi-start CRN: report": results/crn-starts/leaderboard.md
      - "Multi-start CRN: tuning choice": results/crn-starts/crn-starts.md
      - "Multi-start CRN: CMA-ES+CRN4 on LQR7, seeds 0-24": results/crn-starts/cma-es-crn4-lqr7/seeds-0/leaderboard.md
      - "Multi-start CRN: CMA-ES+CRN4 on LQR7, seeds 100-124": results/crn-starts/cma-es-crn4-lqr7/seeds-100/leaderboard.md
  - API reference:
      - ps_envs: api/ps_envs.md
      - ps_solvers: api/ps_solvers.md
  - Changelog: changelog.md
