# The course site: a Jupyter Book (jupyter-book 1.x, pinned in environment.txt) of the notebooks with their
# outputs. Build it from the repository root with
#     BIPEDLAB_FAST=1 jupyter-book build docs/book
# and open docs/book/_build/html/index.html. BIPEDLAB_FAST=1 executes the notebooks on their fast path (the
# same code with small optimisation budgets: 2.5-4 min for notebooks 01-05 on a busy 2-core machine); without
# it you get the full runs. The outputs are cached per notebook (docs/book/_build/.jupyter_cache): only a
# notebook whose code changed runs again; `jupyter-book clean --all docs/book` forgets them (e.g. to switch between fast and full outputs).
# `notebooks` here is a link to the repository's notebooks/ folder, so the book has no copy of its own.
# The test session builds the book too (tests/test_book.py), from the notebooks it has just executed (one run
# each, conftest.py) with `execute_notebooks` switched off, so CI executes every notebook once.
title: "bipedlab: walking with a three-link biped"
author: the bipedlab contributors
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [_build, node_modules, "**/.ipynb_checkpoints", "**/__pycache__"]

execute:
  execute_notebooks: cache
  timeout: 900            # [s] per cell; a full (not fast) optimisation cell takes a few minutes
  allow_errors: false     # a notebook that raises fails the build
  run_in_temp: false      # run next to the notebooks, as a student does

parse:
  myst_enable_extensions: [amsmath, colon_fence, dollarmath, substitution]

html:
  use_issues_button: false
  use_repository_button: false
  use_edit_page_button: false
  home_page_in_navbar: true

# Where the course lives: the ONE place its address is written. The launch buttons of every notebook page
# (Binder, Colab) and the notebooks' first cell (it installs bipedlab on Colab / Kaggle; rewrite it with
# `python -m bipedlab.course.hosted` after changing this) are made from it.
# PLACEHOLDER: the real URL is not known yet; replace github.com/bipedlab-course/bipedlab when it is.
repository:
  url: https://github.com/bipedlab-course/bipedlab
  branch: main
  # The launch links open notebooks/NN_x.ipynb at the repository's root: this book's notebooks/ is a
  # symbolic link, which Colab (it reads files from GitHub) cannot follow.
  path_to_book: ""

launch_buttons:
  notebook_interface: jupyterlab
  binderhub_url: https://mybinder.org     # Binder builds binder/requirements.txt (the pins of environment.txt)
  colab_url: https://colab.research.google.com
  thebe: false

# The site works offline: MathJax and the widgets' embed manager are served from its own _static/npm/,
# installed from the npm registry at the versions pinned in package.json / package-lock.json beside this
# file (`npm ci --prefix docs/book`, once). The extension bipedlab.course.book_site copies them into the site
# and sets `mathjax_path` and `nb_ipywidgets_js` to them; it also warns about a figure without alt text.
sphinx:
  extra_extensions: [bipedlab.course.book_site]
  config:
    nb_merge_streams: true          # one block per stream (the optimisers' progress lines)
    html_show_sourcelink: false
    suppress_warnings: ["mystnb.unknown_mime_type"]
