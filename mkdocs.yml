# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` (preview on 127.0.0.1:8000)
# or `mkdocs build --strict` (what .ci/run does; the site goes to site/).
site_name: gymlab
site_description: Fast, trustworthy multi-seed REINFORCE and DQN baselines on CartPole and Acrobot, compiled with JAX.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _scripts/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - gen-files:
      scripts:
        - docs/_scripts/gen_reference.py
  - mkdocs-jupyter:
      execute: false
      ignore_h1_titles: true  # the nav names the page
      include: ["tutorials/quickstart.ipynb"]
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_if_no_docstring: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - Get started:
      - Install: get-started/install.md
      - Reproduce the study in one command: get-started/reproduce.md
      - A first experiment: get-started/first-experiment.md
      - Reading the results: get-started/reading-results.md
  - Tutorials:
      - The study, step by step: tutorials/study.md
      - A sweep and its report: tutorials/sweep.md
      - The quickstart notebook: tutorials/quickstart.ipynb
  - How-to guides:
      - Tune a preset with a sweep: how-to/tune-a-preset.md
      - Compare with a PyTorch run: how-to/validate.md
      - Train on any Gymnasium env: how-to/gymnasium-envs.md
      - Use gymlab's envs from Stable-Baselines3: how-to/stable-baselines3.md
      - TensorBoard: how-to/tensorboard.md
      - Continue or extend an experiment: how-to/continue.md
      - Run on a Ray cluster: how-to/ray.md
      - Add an algorithm: adding-an-algorithm.md
  - Reference:
      - Command line: reference/cli.md
      - Python API: reference/python-api.md
      - Config fields: reference/config.md
      - Presets: reference/presets.md
      - Results folder: reference/results-folder.md
      - Sweep folder: reference/sweep-folder.md
  - Explanation:
      - Architecture: architecture.md
      - Faithfulness: faithfulness.md
      - Sweeps and successive halving: explanation/sweeps.md
      - Determinism: explanation/determinism.md
      - Performance: explanation/performance.md
      - The reproduction report: reproduction/report.md
      - Tuning the presets: tuning.md
      - "PPO: learning, faithfulness, speed": ppo.md
