# The docs site: `python -m mkdocs build --strict` (tests/test_docs.py builds it into a temporary folder,
# warnings as errors). The pages are docs/*.md. This file sits at the top level because MkDocs refuses a
# docs_dir that is the config file's own folder (docs/mkdocs.yml with docs_dir "." fails its check); the
# built site goes to site/ (ignored by git).
site_name: shade
site_description: Flat, Gouraud and Phong shading on wgpu, offscreen, measured
docs_dir: docs
site_dir: site
theme:
  name: mkdocs
  navigation_depth: 3
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Command line: cli.md
  - Python API: api.md
  - "API: threads, ownership, bad input": api-safety.md
  - Scene format: scene-format.md
  - Cameras and outputs: cameras-outputs.md
  - Lights and views: lights-and-views.md
  - The course: course.md
  - The scanline rasterizer: scanline.md
  - Demo, browser, notebook: interactive.md
  - Batch rendering: batch.md
  - Many views: views.md
  - Many nodes: many-nodes.md
  - Benchmarks: benchmarks.md
  - Perceptual error (FLIP): flip.md
  - What is promised: reliability.md
  - Notes:
      - Inputs, and what batch promises: inputs-and-batch.md
      - Numerical stability: stability.md
      - The cold start: cffi-cold-start.md
      - Shader variants: shader-variants.md
      - The wgpu-py floor and moderngl: floor-vs-moderngl.md
  - Contributing: contributing.md
