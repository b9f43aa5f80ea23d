# The docs site: `mkdocs serve` (live preview on http://127.0.0.1:8000) or
# `mkdocs build --strict` (into site/). Needs the docs extra: pip install -e ".[docs]".
site_name: torchrl_mirror
site_description: REPS, TRPO and A3C as mirror descent and dual averaging on one convex problem, for TorchRL
docs_dir: docs
site_dir: site
exclude_docs: |
  assets/mathjax/README.md
  hooks/
  figures/*.json
  figures/*.csv

theme:
  name: material
  font: false          # no Google Fonts: the site makes no request outside itself
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.arithmatex:   # $...$ and $$...$$, typeset by the MathJax below
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

extra_javascript:
  - assets/mathjax/config.js
  - assets/mathjax/tex-svg.js   # MathJax 3.2.2, served from the site (no CDN)

hooks:
  - docs/hooks/repo_files.py

plugins:
  - search
  - autorefs
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              warn_missing_types: false   # the signatures carry the types
            extensions:
              - docs/hooks/sphinx_roles.py:SphinxRoles
            show_root_heading: false
            show_root_full_path: true
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            scoped_crossrefs: true
            relative_crossrefs: true
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - The unified view: theory.md
  - Losses:
      - Overview: losses/README.md
      - R_C, conditional entropy: losses/conditional_entropy.md
      - D_C, conditional divergence: losses/conditional_divergence.md
      - The REPS dual: losses/reps_dual.md
      - R_S, Shannon entropy: losses/shannon_entropy.md
      - The surrogate and its critic: losses/surrogate.md
  - Optimizers: optim.md
  - Recipes:
      - TRPO: trpo.md
      - MDPO: mdpo.md
      - REPS: reps.md
      - A3C: a3c.md
  - Benchmarks: benchmarks.md
  - API reference:
      - Overview: api/index.md
      - torchrl_mirror.exact: api/exact.md
      - torchrl_mirror.objectives: api/objectives.md
      - torchrl_mirror.optim: api/optim.md
      - torchrl_mirror.envs: api/envs.md
      - torchrl_mirror.models: api/models.md
      - torchrl_mirror.training: api/training.md
