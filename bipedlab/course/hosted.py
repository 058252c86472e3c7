"""The first code cell of every notebook: on a hosted runtime without bipedlab (Colab, Kaggle), install it.

The cell cannot call the package (it runs before the package exists), so its text is generated here,
tested, and written into the notebooks by ``python -m bipedlab.course.hosted [notebooks ...]`` (``--check``:
exit 1 when a notebook's cell differs). What it does when it runs:

* bipedlab importable (a local install, Binder, which installs it from ``binder/``): nothing, silently;
* not importable on a hosted runtime (:data:`HOSTED_ENV_VARS`): says so, clones the repository
  (``git clone --depth 1``, next to the notebook), ``pip install -e`` it (the package, its dependencies and
  the stored results in ``docs/results`` that some notebooks load) and puts it on this kernel's path, so no
  restart is needed;
* not importable elsewhere (a local Python without the package): raises ModuleNotFoundError with the
  one-line set-up command, and installs nothing.

The site (jupyter-book) does not show the cell (tag ``remove-cell``); the notebooks that the launch
buttons open have it. The repository and branch come from the course site's configuration, ``docs/book/_config.yml``
(``repository: url, branch``), the one place they are written (the site's launch buttons use them too).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import NamedTuple

CELL_TITLE = "# Run me first on Colab / Kaggle:"
"""The first line of the cell, by which it is found again (and replaced) in a notebook."""
HOSTED_ENV_VARS = ("COLAB_RELEASE_TAG", "KAGGLE_KERNEL_RUN_TYPE")
"""Environment variables that Google Colab and Kaggle set in their kernels."""
CELL_ID = "install-bipedlab-on-hosted-runtimes"
CHECKOUT_FOLDER = "bipedlab-src"
BOOK_CONFIG = Path(__file__).resolve().parents[2] / "docs" / "book" / "_config.yml"


class Repository(NamedTuple):
    """Where the course lives: the git URL and the branch the launch links and the installer use."""

    url: str
    branch: str


def repository(config: Path = BOOK_CONFIG) -> Repository:
    """The ``repository`` entry of the course site's configuration (``docs/book/_config.yml``)."""
    import yaml

    entry = yaml.safe_load(Path(config).read_text()).get("repository") or {}
    if not entry.get("url"):
        raise ValueError(f"config: {config} has no repository.url")
    return Repository(str(entry["url"]), str(entry.get("branch", "main")))


def install_cell(repo: Repository) -> str:
    """The source of the first cell, for ``repo``."""
    return f'''{CELL_TITLE} it installs bipedlab when it is missing (a local install: it does nothing).
import importlib.util, os, subprocess, sys
if importlib.util.find_spec("bipedlab") is None:
    if not any(name in os.environ for name in {HOSTED_ENV_VARS!r}):
        raise ModuleNotFoundError("bipedlab is not installed: in a clone of {repo.url}, run "
                                  "`python -m pip install -r environment.txt`")
    print("bipedlab is not installed on this hosted runtime: cloning {repo.url} (branch {repo.branch}) "
          "into ./{CHECKOUT_FOLDER} and installing it with pip (a minute or two) ...", flush=True)
    if not os.path.isdir("{CHECKOUT_FOLDER}"):
        subprocess.run(["git", "clone", "--depth", "1", "--branch", "{repo.branch}", "{repo.url}", "{CHECKOUT_FOLDER}"], check=True)
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "-e", "{CHECKOUT_FOLDER}"], check=True)
    sys.path.insert(0, os.path.abspath("{CHECKOUT_FOLDER}"))  # this kernel sees it without a restart
    print("bipedlab installed.")'''


def _first_code_cell(nb: dict) -> int | None:
    return next((i for i, c in enumerate(nb["cells"]) if c.get("cell_type") == "code"), None)


def with_install_cell(nb: dict, source: str) -> dict:
    """Notebook ``nb`` (parsed JSON, modified in place) with ``source`` as its first code cell: the cell
    replaced when it is there already (found by :data:`CELL_TITLE`), inserted before the first code cell
    otherwise."""
    first = _first_code_cell(nb)
    # remove-cell: the course site (jupyter-book) leaves it out of the pages; it matters where the notebook runs
    cell = {"cell_type": "code", "execution_count": None, "metadata": {"tags": ["remove-cell"]}, "outputs": [],
            "source": source.splitlines(keepends=True)}  # nbformat's layout on disk: one string per line
    if (nb.get("nbformat", 0), nb.get("nbformat_minor", 0)) >= (4, 5):  # nbformat 4.5 gives every cell an id
        cell["id"] = CELL_ID
    if first is not None and "".join(nb["cells"][first]["source"]).startswith(CELL_TITLE):
        nb["cells"][first] = cell
    else:
        nb["cells"].insert(len(nb["cells"]) if first is None else first, cell)
    return nb


def main(argv=None) -> int:
    from bipedlab.course.release import default_notebooks
    from bipedlab.course.strip_notebooks import dumps

    parser = argparse.ArgumentParser(prog="python -m bipedlab.course.hosted", description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", help="notebooks (default: the repository's notebooks/*.ipynb)")
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if a cell is missing or differs")
    args = parser.parse_args(argv)
    source = install_cell(repository())
    paths = [Path(p) for p in args.paths] or sorted(default_notebooks().glob("*.ipynb"))
    stale = []
    for path in paths:
        text = path.read_text(encoding="utf-8")
        new = dumps(with_install_cell(json.loads(text), source))
        if new != text:
            stale.append(path)
            if not args.check:
                path.write_text(new, encoding="utf-8")
    for path in stale:
        print(f"{path}: {'first cell missing or stale' if args.check else 'first cell written'}")
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
