# The documentation site: docs/*.md and an API reference generated from the docstrings.
# Build: `make docs` (mkdocs build --strict into site/: every warning, a broken link or anchor
# included, fails the build). Browse while editing: `.venv/bin/mkdocs serve`.
site_name: overtake-cosim
site_description: >-
  Autonomous-overtaking studies: a SUMO co-simulation with a dynamic bicycle ego, a convex QP
  overtaking planner and batch statistics
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: true

nav:
  - Home: index.md
  - Architecture: architecture.md
  - The planner: planner.md
  - The co-simulation: cosim.md
  - File formats: formats.md
  - From Python: python.md
  - Extending the tool: extending.md
  - API reference: api/index.md     # generated: tools/mkdocs_api.py

# Links between pages, to a page's headings and in the nav are checked; with strict, a
# problem fails the build.
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

theme:
  name: material
  font: false              # the system's fonts: the site loads nothing from elsewhere
  features:
    - navigation.indexes
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list
  - pymdownx.superfences
  - pymdownx.highlight:
      use_pygments: true
  - pymdownx.inlinehilite

hooks:
  - tools/mkdocs_api.py      # the API reference pages, one per public module

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null          # the docstrings are prose (Markdown), no sections
            show_root_heading: true
            show_root_full_path: true
            show_source: true
            show_if_no_docstring: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 2
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            filters: ["!^_"]
            merge_init_into_class: true

watch:
  - ego
  - cosim
  - sumo_net
  - tools
