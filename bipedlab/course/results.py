"""Stored results: numbers that a notebook states but does not compute in its own run.

Some figures come from runs too long for a notebook (a 12 s closed loop of the NMPC, a benchmark on an
idle machine, a search of 50000 evaluations). The script that makes such a figure writes it, with the
date, the machine (``uname -a``, the number of cores, the load average) and the command line, to
``docs/results/<name>.json`` through :func:`write_result`; the notebook loads it with :func:`load_result`
and shows it. One file is one run: the numbers of one table come from one machine state.

``tests/test_notebook_numbers.py`` holds the notebooks to this: a number stated beside the report must be
in a code cell of its notebook or in a stored result that the notebook loads.
"""
from __future__ import annotations

import datetime
import json
import os
import platform
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

RESULTS_DIR = Path(__file__).resolve().parents[2] / "docs" / "results"


@dataclass(frozen=True)
class Machine:
    """Where a result was measured: ``uname`` is ``uname -a``'s fields, ``cores`` os.cpu_count(),
    ``load`` the 1, 5 and 15 minute load averages when the result was written (at the end of the run: the
    15-minute figure covers most runs)."""

    uname: str
    cores: int
    load: tuple[float, float, float]

    @classmethod
    def here(cls) -> Machine:
        u = platform.uname()
        uname = " ".join((u.system, u.node, u.release, u.version, u.machine))
        return cls(uname=uname, cores=os.cpu_count() or 1, load=tuple(round(x, 2) for x in os.getloadavg()))


@dataclass(frozen=True)
class StoredResult:
    """One stored run: ``results`` is the script's own JSON tree (names and numbers)."""

    name: str
    command: str
    date: str
    machine: Machine
    results: dict[str, Any]

    def provenance(self) -> str:
        """One line to print under the numbers: what made them, when, where."""
        load = ", ".join(f"{x:.2f}" for x in self.machine.load)
        return (f"stored result {self.name}.json: `{self.command}` on {self.date}, {self.machine.cores} cores "
                f"(load average {load} at the end), {self.machine.uname}")


def _check_name(name: str) -> str:
    if not isinstance(name, str):
        raise TypeError(f"name must be a str (a file name in docs/results without .json), got {type(name).__name__}")
    if not name or "/" in name or "\\" in name or name.endswith(".json"):
        raise ValueError(f"name must be a bare file name in docs/results without .json, got {name!r}")
    return name


def result_path(name: str) -> Path:
    """The file of the stored result ``name``: ``docs/results/<name>.json``."""
    return RESULTS_DIR / f"{_check_name(name)}.json"


def write_result(name: str, results: dict[str, Any], argv: list[str] | None = None,
                 machine: Machine | None = None, directory: Path | None = None) -> Path:
    """Write ``results`` (a JSON-serialisable dict) as the stored result ``name``, with the date and time (UTC),
    the machine (:meth:`Machine.here`, now) and the command line (``argv``, default ``sys.argv``, run with ``python``). Returns the path."""
    _check_name(name)
    if not isinstance(results, dict):
        raise TypeError(f"results must be a dict of names to numbers, got {type(results).__name__}")
    argv = sys.argv if argv is None else argv
    machine = Machine.here() if machine is None else machine
    record = {
        "command": "python " + " ".join(shlex.quote(a) for a in argv),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": {"uname": machine.uname, "cores": machine.cores, "load": list(machine.load)},
        "results": results,
    }
    path = (RESULTS_DIR if directory is None else Path(directory)) / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1, allow_nan=False) + "\n")
    return path


def load_result(name: str, directory: Path | None = None) -> StoredResult:
    """Read the stored result ``name`` (``docs/results/<name>.json``, or ``directory``)."""
    path = (RESULTS_DIR if directory is None else Path(directory)) / f"{_check_name(name)}.json"
    if not path.is_file():
        raise ValueError(f"no stored result {name!r}: {path} does not exist (run the script named in the notebook)")
    record = json.loads(path.read_text())
    m = record["machine"]
    return StoredResult(name=name, command=record["command"], date=record["date"],
                        machine=Machine(uname=m["uname"], cores=int(m["cores"]), load=tuple(m["load"])),
                        results=record["results"])
