"""Strip the notebooks' outputs before committing them, and check what is committed.

The notebooks are committed without outputs, execution counts or saved widget state: diffs stay
readable, and CI executes every notebook from scratch anyway. Every cell carries a unique ``id`` (nbformat
4.5; nbformat warns of a cell without one, and a future version refuses it): stripping gives a cell that
lacks one an id derived from its position and source, so the same file strips to the same bytes.
JupyterLab autosaves outputs into the file you are working on; that is fine — only what goes into git must
be clean.

Command line::

    python -m bipedlab.course.strip_notebooks                  # strip notebooks/*.ipynb in place
    python -m bipedlab.course.strip_notebooks a.ipynb b.ipynb  # strip these
    python -m bipedlab.course.strip_notebooks --check          # exit 1 if a *staged* notebook carries outputs
    python -m bipedlab.course.strip_notebooks --install-hook   # a git pre-commit hook running --check

:func:`problems` says what is not clean in a notebook (a dict), :func:`strip` removes it, and
:func:`committed_text` reads the version in the git index (``git show :path``), which is what
``tests/test_notebooks_clean.py`` checks.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from pathlib import Path

CELL_METADATA_DROPPED = ("execution", "ExecuteTime", "collapsed", "scrolled")
"""Per-cell metadata that records a run (timings, output folding), not content."""

HOOK = """#!/bin/sh
# bipedlab: refuse to commit notebooks that carry outputs (installed by
# `python -m bipedlab.course.strip_notebooks --install-hook`; delete this file to remove it).
exec "{python}" -m bipedlab.course.strip_notebooks --check
"""


def problems(nb: dict) -> list[str]:
    """What keeps notebook ``nb`` (parsed JSON) from being clean; ``[]`` when it is clean."""
    found = []
    outputs = [i for i, c in enumerate(nb.get("cells", [])) if c.get("outputs")]
    counts = [i for i, c in enumerate(nb.get("cells", [])) if c.get("execution_count") is not None]
    if outputs:
        found.append(f"outputs in cells {outputs}")
    if counts:
        found.append(f"execution counts in cells {counts}")
    if "widgets" in nb.get("metadata", {}):
        found.append("saved widget state")
    ids = [c.get("id") for c in nb.get("cells", [])]
    missing = [i for i, cell_id in enumerate(ids) if not cell_id]
    repeated = sorted({cell_id for cell_id in ids if cell_id and ids.count(cell_id) > 1})
    if missing:
        found.append(f"no cell id in cells {missing}")
    if repeated:
        found.append(f"cell ids used twice: {repeated}")
    return found


def _new_cell_id(index: int, cell: dict, taken: set) -> str:
    """An id for a cell that has none: from its position and source (the same file strips the same way)."""
    seed = f"{index}:{''.join(cell.get('source', ''))}"
    while True:
        cell_id = hashlib.sha1(seed.encode()).hexdigest()[:8]
        if cell_id not in taken:
            return cell_id
        seed += "+"


def strip(nb: dict) -> dict:
    """``nb`` without outputs, execution counts, widget state and run metadata, and with an id on every
    cell (modified in place)."""
    taken = {c.get("id") for c in nb.get("cells", []) if c.get("id")}
    seen = set()
    for index, cell in enumerate(nb.get("cells", [])):
        if not cell.get("id") or cell["id"] in seen:  # (a repeated id: the first cell keeps it)
            cell["id"] = _new_cell_id(index, cell, taken)
            taken.add(cell["id"])
        seen.add(cell["id"])
        if cell.get("cell_type") == "code":
            cell["outputs"] = []
            cell["execution_count"] = None
        meta = cell.get("metadata", {})
        for key in CELL_METADATA_DROPPED:
            meta.pop(key, None)
    meta = nb.setdefault("metadata", {})
    meta.pop("widgets", None)
    if "language_info" in meta:  # the kernel adds its version, mimetype, ... on every run
        meta["language_info"] = {"name": meta["language_info"].get("name", "python")}
    return nb


def dumps(nb: dict) -> str:
    """The notebook as JSON text in nbformat's layout (indent 1, UTF-8, final newline)."""
    return json.dumps(nb, indent=1, ensure_ascii=False) + "\n"


def strip_file(path) -> bool:
    """Strip one ``.ipynb`` in place; returns True when it changed."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    new = dumps(strip(json.loads(text)))
    if new != text:
        path.write_text(new, encoding="utf-8")
        return True
    return False


def _git(args, cwd) -> subprocess.CompletedProcess | None:
    try:
        return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=False)
    except (FileNotFoundError, OSError):  # no git on this machine
        return None


def git_root(path) -> Path | None:
    """The top of the git work tree that holds ``path``, or None outside a git checkout."""
    path = Path(path).resolve()
    done = _git(["rev-parse", "--show-toplevel"], path if path.is_dir() else path.parent)
    if done is None or done.returncode != 0:
        return None
    return Path(done.stdout.strip())


def committed_text(path) -> str | None:
    """The version of ``path`` in the git index (what the next commit holds: ``git show :path``).

    None outside a git checkout or when the file is not tracked (not committed, nothing to check).
    """
    path = Path(path).resolve()
    root = git_root(path)
    if root is None:
        return None
    relative = path.relative_to(root).as_posix()
    done = _git(["show", f":{relative}"], root)
    if done is None or done.returncode != 0:
        return None
    return done.stdout


def staged_notebooks(root) -> list[Path]:
    """Notebooks added or modified in the git index of the checkout at ``root``."""
    done = _git(["diff", "--cached", "--name-only", "--diff-filter=AM", "--", "*.ipynb"], root)
    if done is None or done.returncode != 0:
        return []
    return [Path(root) / name for name in done.stdout.split()]


def install_hook(root) -> Path:
    """Write ``.git/hooks/pre-commit`` (it runs ``--check``); refuses to replace a different hook."""
    done = _git(["rev-parse", "--git-path", "hooks"], root)
    if done is None or done.returncode != 0:
        raise ValueError(f"{root} is not inside a git checkout")
    hooks = Path(root) / done.stdout.strip()
    hooks.mkdir(parents=True, exist_ok=True)
    hook = hooks / "pre-commit"
    text = HOOK.format(python=sys.executable)
    if hook.exists() and hook.read_text() != text:
        raise ValueError(f"{hook} exists already; add `python -m bipedlab.course.strip_notebooks --check` to it")
    hook.write_text(text)
    hook.chmod(0o755)
    return hook


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bipedlab.course.strip_notebooks", description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", help="notebooks to strip (default: notebooks/*.ipynb)")
    parser.add_argument("--check", action="store_true",
                        help="check the staged notebooks (git index) instead of stripping; exit 1 if one is not clean")
    parser.add_argument("--install-hook", action="store_true", help="install a git pre-commit hook running --check")
    args = parser.parse_args(argv)
    root = git_root(Path.cwd())
    if args.install_hook:
        if root is None:
            parser.error("not inside a git checkout")
        print(f"installed {install_hook(root)}")
        return 0
    if args.check:
        if root is None:
            parser.error("not inside a git checkout")
        paths = [Path(p).resolve() for p in args.paths] or staged_notebooks(root)
        bad = []
        for path in paths:
            text = committed_text(path)
            found = problems(json.loads(text)) if text else []
            if found:
                bad.append(path)
                print(f"{path.relative_to(root)}: {', '.join(found)}", file=sys.stderr)
        if bad:
            names = " ".join(str(p.relative_to(root)) for p in bad)
            print(f"strip them and stage again:  python -m bipedlab.course.strip_notebooks {names} && git add {names}",
                  file=sys.stderr)
            return 1
        return 0
    paths = [Path(p) for p in args.paths] or sorted(Path("notebooks").glob("*.ipynb"))
    if not paths:
        parser.error("no notebooks given and none in ./notebooks")
    for path in paths:
        print(f"{'stripped' if strip_file(path) else 'clean   '} {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
