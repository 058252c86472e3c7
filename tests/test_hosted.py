"""The notebooks' first cell (bipedlab.course.hosted): silent where bipedlab is installed, an install on a
hosted runtime without it (saying what it does), a clear error on a local Python without it; every notebook
carries the current cell; the Binder configuration installs environment.txt's pins."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import nbformat
import yaml

from bipedlab.course.hosted import CELL_TITLE, install_cell, main, repository, with_install_cell

REPO = Path(__file__).resolve().parents[1]
CELL = install_cell(repository())
CONFIG = yaml.safe_load((REPO / "docs" / "book" / "_config.yml").read_text())


def run_cell(cwd: Path, *python_flags: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *python_flags, "-c", CELL], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=60)


def test_the_cell_uses_the_repository_of_the_book_config():
    assert f'"{CONFIG["repository"]["url"]}"' in CELL and f'"{CONFIG["repository"]["branch"]}"' in CELL


def test_every_notebook_starts_with_the_current_cell():
    assert main(["--check"]) == 0  # `python -m bipedlab.course.hosted` rewrites them after a change
    for path in sorted((REPO / "notebooks").glob("*.ipynb")):
        code = [c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code"]
        assert "".join(code[0]["source"]) == CELL, path.name
        assert "%matplotlib inline" in "".join(code[1]["source"]), path.name
        nbformat.validate(nbformat.reads(path.read_text(), as_version=4))  # e.g. the cell has its id


def test_with_bipedlab_installed_the_cell_does_nothing(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO), "COLAB_RELEASE_TAG": "yes"}
    done = run_cell(tmp_path, env=env)
    assert (done.returncode, done.stdout, done.stderr) == (0, "", "")
    assert list(tmp_path.iterdir()) == []


def test_a_local_python_without_bipedlab_gets_the_set_up_command_and_no_install(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("COLAB_RELEASE_TAG", "KAGGLE_KERNEL_RUN_TYPE")}
    done = run_cell(tmp_path, "-I", "-S", env=env)  # -S: no site-packages, so no bipedlab
    assert done.returncode != 0
    assert "ModuleNotFoundError: bipedlab is not installed" in done.stderr and "environment.txt" in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_on_colab_without_bipedlab_it_says_what_it_does_and_clones_the_repository(tmp_path):
    fake_bin = tmp_path / "bin"
    fake_bin.mkdir()
    (fake_bin / "git").write_text(f'#!/bin/sh\necho "$@" > {tmp_path / "git-args"}\nexit 1\n')
    (fake_bin / "git").chmod(0o755)
    work = tmp_path / "content"
    work.mkdir()
    env = {**os.environ, "PATH": f"{fake_bin}{os.pathsep}{os.environ['PATH']}", "COLAB_RELEASE_TAG": "release-1"}
    done = run_cell(work, "-I", "-S", env=env)
    assert done.returncode != 0 and "CalledProcessError" in done.stderr  # the fake git fails: nothing installed
    assert "bipedlab is not installed on this hosted runtime: cloning" in done.stdout
    repo = CONFIG["repository"]
    assert (tmp_path / "git-args").read_text().split() == ["clone", "--depth", "1", "--branch", repo["branch"],
                                                           repo["url"], "bipedlab-src"]


def test_the_cell_is_inserted_before_the_first_code_cell_and_replaced_in_place():
    nb = {"cells": [{"cell_type": "markdown", "source": "# title"},
                    {"cell_type": "code", "source": "%matplotlib inline", "outputs": []}]}
    once = with_install_cell(nb, "# Run me first on Colab / Kaggle: old text")
    assert ["".join(c["source"]) for c in once["cells"]] == ["# title", "# Run me first on Colab / Kaggle: old text",
                                                    "%matplotlib inline"]
    twice = with_install_cell(once, CELL)
    assert ["".join(c["source"]) for c in twice["cells"]] == ["# title", CELL, "%matplotlib inline"]
    assert CELL.startswith(CELL_TITLE)


def test_binder_installs_the_pins_of_environment_txt():
    # repo2docker runs `pip install -r binder/requirements.txt` from the repository root: the nested -r is
    # relative to binder/, the `-e .` inside environment.txt to the root
    lines = [line.strip() for line in (REPO / "binder" / "requirements.txt").read_text().splitlines()
             if line.strip() and not line.startswith("#")]
    assert lines == ["-r ../environment.txt"]
    assert (REPO / "binder" / "runtime.txt").read_text().strip() == "python-3.11"
    assert "-e .[distributed]" in (REPO / "environment.txt").read_text().splitlines()
