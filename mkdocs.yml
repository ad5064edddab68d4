site_name: smc-lab
site_description: Sliding-mode control of robot arms, live in the browser and headless.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  figures/*.md
  bench/*.md
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - User guide:
      - The dashboard: dashboard.md
      - Other arms: arms.md
      - The real arm: real-arm.md
      - Gain landscapes: landscapes.md
      - Tuning: tune.md
  - Teaching: teaching.md
  - Headless:
      - The headless core: headless.md
      - The letter: letter.md
      - API: api.md
  - Architecture: architecture.md
  - Speed and memory: performance.md
  - Security: security.md
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [docs]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            show_source: false
            members_order: source
            docstring_style: google
            show_root_heading: true
            heading_level: 2
