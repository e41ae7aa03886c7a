# The documentation site: `make docs` (mkdocs build --strict into site/), `mkdocs serve` to preview.
# Builds offline: no plugin or extension here fetches anything at build time.
site_name: flexarm
site_description: "Flexible-link robot arms: a validated multibody simulator, Gymnasium envs, classical and RL controllers"
docs_dir: docs
site_dir: site
strict: true
# page.html links (not page/): the built site also works opened from disk (file://)
use_directory_urls: false

theme:
  name: material
  font: false  # the system fonts: no request to a font CDN when a page is viewed
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - toc.follow
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      primary: indigo
      toggle:
        icon: material/brightness-4
        name: Light mode

# Broken links and anchors are warnings, so strict makes them errors.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

# Not pages: the API pages' Griffe extension, and the optimal-control benchmark's report
# (benchmarks/optimal_control.py writes it; optimal-control.md includes it).
exclude_docs: |
  _ext/
  optimal_control.md
# The old single-page guide, kept as a map of where each section went.
not_in_nav: |
  guide.md

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      base_path: [docs]
      check_paths: true

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            # the docstrings' Sphinx roles (:class:, :func:, :math: ...) as optional cross-references and math
            extensions:
              - docs/_ext/sphinx_roles.py:SphinxRoles
            heading_level: 2
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_bases: true
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            filters: ["!^_"]
            show_if_no_docstring: false

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model and its validation: model.md
  - Environments:
      - "The environment: FlexArm-v0": env.md
      - Batched simulation: batched.md
      - "The chain arms: two and three links": chains.md
      - "Two-link arm: the joint-2 stator study": two_link_stator.md
  - Control:
      - Controllers: controllers.md
      - Optimal control: optimal-control.md
  - Learning:
      - Reinforcement learning: training.md
      - Sweeps and shipped agents: sweeps.md
      - "Task-family agents: the pilots": family_agents.md
      - "Ray's overhead for sweeps": sweep_overhead.md
      - Sweep results:
          - smoke: sweeps/smoke/results.md
          - family: sweeps/family/results.md
          - family_scratch: sweeps/family_scratch/results.md
          - two_link: sweeps/two_link/results.md
          - two_link_residual: sweeps/two_link_residual/results.md
  - Speed: speed.md
  - API reference:
      - Environments: api/envs.md
      - Configurations: api/config.md
      - Batched envs and SB3: api/vector.md
      - Controllers: api/controllers.md
  - Developer guide: developer.md

# Math: MathJax 3 shipped with the docs (docs/javascripts/mathjax, Apache-2.0), so pages typeset offline.
extra_javascript:
  - javascripts/mathjax-config.js
  - javascripts/mathjax/tex-svg.js
