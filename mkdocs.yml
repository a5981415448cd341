# The documentation site: `make docs-site` builds it into site/ with warnings as errors
# (tests/package/test_docs_site.py does the same in CI). The API reference is generated
# at build time from the installed package's docstrings (docs/reference/gen_pages.py).
site_name: hurex-mj
site_description: MuJoCo digital twin of the HuREx pneumatic knee exoskeleton gait trainer
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, navigation.indexes, content.code.copy]
markdown_extensions:
  - tables
  - admonition
  - toc: {permalink: true}
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
plugins:
  - search
  - gen-files:
      scripts: [docs/reference/gen_pages.py]
  - literate-nav:
      nav_file: SUMMARY.md
  - mkdocstrings:
      handlers:
        python:
          # `docs` holds no package: griffe then loads the INSTALLED hurex_mj, where
          # controllers/, scenarios/ and assets/ are mapped in (a checkout has them at the top).
          paths: [docs]
          options:
            docstring_style: sphinx
            show_source: false
            members_order: source
            show_root_heading: true
            show_if_no_docstring: false
            filters: ["!^_"]
nav:
  - Home: index.md
  - Architecture: architecture.md
  - Controllers, scenarios, command line: using.md
  - Results: results.md
  - Faults and the supervisor: faults.md
  - Sweeps: sweeps.md
  - Learning agents: learning.md
  - Bridge: bridge.md
  - The pneumatic muscle: muscle.md
  - Videos: videos.md
  - Parameters: parameters.md
  - Inside the twin: internals.md
  - Developing hurex-mj: development.md
  - Known limitations: limitations.md
  - API reference: reference/
exclude_docs: |
  reference/gen_pages.py
