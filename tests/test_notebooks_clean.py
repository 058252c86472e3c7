"""Notebooks are committed stripped: no outputs, no execution counts, no widget state.

What is checked is the version in the git index (``git show :notebooks/x.ipynb``: what is committed, or
staged for the next commit), not the file on disk: JupyterLab autosaves outputs into the notebook a
student is running, and that must not fail their ``pytest``. Outside a git checkout (e.g. an unpacked
archive) there is nothing committed to check and the test is skipped. Strip with
``python -m bipedlab.course.strip_notebooks``.
"""
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from bipedlab.course import strip_notebooks as sn

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
IN_GIT = sn.git_root(ROOT) is not None

needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def test_there_are_notebooks():
    assert NOTEBOOKS, "no notebooks found in notebooks/"


@pytest.mark.skipif(not IN_GIT, reason="not a git checkout: nothing committed to check")
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_committed_notebook_is_stripped(path):
    text = sn.committed_text(path)
    if text is None:
        pytest.skip(f"{path.name} is not tracked by git yet")
    found = sn.problems(json.loads(text))
    assert not found, (f"{path.name} as committed/staged carries {', '.join(found)}; strip it with "
                       f"`python -m bipedlab.course.strip_notebooks {path.relative_to(ROOT)}` and `git add` it again")


# ------------------------------------------------------------------------------------ the tools themselves

def _dirty(nb: dict) -> dict:
    nb = json.loads(json.dumps(nb))
    code = next(c for c in nb["cells"] if c["cell_type"] == "code")
    code["execution_count"] = 3
    code["outputs"] = [{"output_type": "stream", "name": "stdout", "text": ["hello\n"]}]
    code["metadata"]["execution"] = {"iopub.status.busy": "2026-01-01T00:00:00"}
    nb["metadata"]["widgets"] = {"application/vnd.jupyter.widget-state+json": {"state": {}}}
    nb["metadata"]["language_info"] = {"name": "python", "version": "3.11.7", "mimetype": "text/x-python"}
    return nb


def _git(root, *args):
    subprocess.run(["git", *args], cwd=root, check=True, capture_output=True,
                   env={"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
                        "GIT_COMMITTER_EMAIL": "t@t", "HOME": str(root), "PATH": "/usr/bin:/bin"})


@pytest.fixture
def repo(tmp_path):
    """A git checkout with one clean notebook committed."""
    clean = sn.strip(json.loads(NOTEBOOKS[0].read_text()))  # clean even if the local copy has outputs
    (tmp_path / "notebooks").mkdir()
    path = tmp_path / "notebooks" / "n.ipynb"
    path.write_text(sn.dumps(clean))
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "commit", "-qm", "clean")
    return tmp_path, path, clean


def test_problems_and_strip():
    clean = sn.strip(json.loads(NOTEBOOKS[0].read_text()))
    dirty = _dirty(clean)
    found = sn.problems(dirty)
    assert len(found) == 3 and "saved widget state" in found
    stripped = sn.strip(dirty)
    assert sn.problems(stripped) == []
    assert stripped == sn.strip(json.loads(json.dumps(clean)))
    assert all("execution" not in c["metadata"] for c in stripped["cells"])
    assert stripped["metadata"]["language_info"] == {"name": "python"}


def test_a_cell_without_an_id_or_with_a_repeated_one_is_caught_and_stripping_gives_it_one():
    clean = sn.strip(json.loads(NOTEBOOKS[0].read_text()))
    broken = json.loads(json.dumps(clean))
    del broken["cells"][0]["id"]
    broken["cells"][2]["id"] = broken["cells"][1]["id"]
    found = sn.problems(broken)
    assert "no cell id in cells [0]" in found and any("used twice" in f for f in found)
    stripped = sn.strip(json.loads(json.dumps(broken)))
    assert sn.problems(stripped) == []
    assert stripped["cells"][1]["id"] == clean["cells"][1]["id"]   # the first of a repeated id keeps it
    assert stripped == sn.strip(json.loads(json.dumps(broken)))    # the same file strips the same way


@needs_git
def test_autosaved_outputs_in_the_working_copy_do_not_fail(repo):
    root, path, clean = repo
    path.write_text(sn.dumps(_dirty(clean)))  # JupyterLab's autosave after running the notebook
    text = sn.committed_text(path)
    assert text is not None and sn.problems(json.loads(text)) == []
    assert sn.problems(json.loads(path.read_text()))  # ... although the file itself has outputs


@needs_git
def test_staged_outputs_are_caught_and_the_hook_refuses_them(repo, monkeypatch, capsys):
    root, path, clean = repo
    path.write_text(sn.dumps(_dirty(clean)))
    _git(root, "add", str(path))
    assert sn.problems(json.loads(sn.committed_text(path)))
    monkeypatch.chdir(root)
    assert sn.main(["--check"]) == 1
    assert "python -m bipedlab.course.strip_notebooks notebooks/n.ipynb" in capsys.readouterr().err
    hook = sn.install_hook(root)
    assert hook.exists() and "--check" in hook.read_text()
    # the one-command fix: strip, stage, and the check passes
    assert sn.main([str(path)]) == 0
    _git(root, "add", str(path))
    assert sn.main(["--check"]) == 0
    assert path.read_text() == sn.dumps(clean)  # stripping gives back the committed layout byte for byte


def test_outside_git_there_is_nothing_committed(tmp_path):
    path = tmp_path / "n.ipynb"
    path.write_text(NOTEBOOKS[0].read_text())
    if sn.git_root(tmp_path) is not None:
        pytest.skip("the temporary directory is inside a git checkout")
    assert sn.committed_text(path) is None
