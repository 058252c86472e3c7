"""Every number a notebook states beside the report is computed or loaded, not typed.

The rule (issue 16), checked on the committed notebooks without executing them:

* A *claim block* is a paragraph or list item of a markdown cell that mentions the report ("report",
  "report's"), or a row of a markdown table whose header mentions it.
* Every number in a claim block must be backed, in one of two ways:
  - the same value is written in a code cell of that notebook (the report's numbers as constants that a
    cell compares with, or our numbers in an ``assert`` with its tolerance); or
  - the markdown cell declares a stored result, ``<!-- from: docs/results/NAME.json -->``, the notebook
    loads it (``load_result("NAME")``), and the number is one of the file's values at the precision written
    (0.37 backs 0.3712; 26 backs 26.0).
* Not numbers in this sense: cross-references (eq. 14, Table 1, Figures 7-10, section 2.3.8, notebook 05,
  Part II), multi-dot section labels (2.3.8) and digits inside names (``TABLE1_SLOW_GAIT``, q1, l_2).

Signs are ignored (the report writes -29 N, a cell may hold 29 with a direction of -1).
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from bipedlab.course.results import RESULTS_DIR, Machine, load_result, write_result

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]_*.ipynb"))

REPORT = re.compile(r"\breport", re.IGNORECASE)
STORED = re.compile(r"<!--\s*from:\s*docs/results/([\w.-]+)\.json\s*-->")
# a number: not glued to a name (q1, l_2, TABLE1_) or to another number's dot
NUMBER = re.compile(r"(?<![\w.])(\d+(?:\.\d+)*)(?![\w])")
LABEL = re.compile(
    r"\b(?:eqs?\.|equations?|Tables?|Figures?|Figs?\.|sections?|§|notebooks?|Part|Exercises?|cells?|issue)"
    r"\s*((?:\d+(?:\.\d+)*[a-z]?(?:\s*(?:[–,-]|and|to|&)\s*)?)+)", re.IGNORECASE)
SUPERSCRIPTS = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")
POWER = re.compile(r"(\d+(?:\.\d+)?)\s*(?:\^\{?(-?\d+)\}?|([⁰¹²³⁴⁵⁶⁷⁸⁹⁻]+))")


def _power(match: re.Match) -> str:
    """10⁵, 10^{-3}: the value they write (1e+05 is written 100000 in a cell as well as 1e5)."""
    exponent = match.group(2) if match.group(2) is not None else match.group(3).translate(SUPERSCRIPTS)
    return f" {float(match.group(1)) ** int(exponent):.12g} "


def claim_blocks(markdown: str) -> list[str]:
    """The paragraphs, list items and table rows of a markdown cell that speak of the report."""
    blocks, current, table_header = [], [], None

    def flush():
        if current:
            blocks.append(" ".join(current))
            current.clear()

    for line in markdown.splitlines():
        stripped = line.strip()
        if stripped.startswith("|"):
            flush()
            if table_header is None:
                table_header = stripped
            if re.fullmatch(r"\|[\s:|-]+\|?", stripped):
                continue
            blocks.append(stripped if REPORT.search(table_header) is None else stripped + " (report table)")
            continue
        table_header = None
        if not stripped or re.match(r"([*+-]|\d+\.)\s", stripped) or stripped.startswith("#"):
            flush()
        if stripped:
            current.append(stripped)
    flush()
    return [b for b in blocks if REPORT.search(b)]


def numbers_in(text: str) -> list[str]:
    """The numbers stated in ``text``, cross-references and names left out."""
    text = STORED.sub(" ", text)
    text = POWER.sub(_power, text)
    text = re.sub(r"\\[a-zA-Z]+", " ", text)                     # LaTeX commands (\tfrac, \dot) are not text
    text = re.sub(r"[_^]\{[^}]*\}|_[0-9a-zA-Z]", " ", text)      # sub- and superscript indices (q_1, x_{k+1})
    text = LABEL.sub(" ", text)
    return [m for m in NUMBER.findall(text) if m.count(".") <= 1]


def code_values(cells) -> set[float]:
    """Every numeric literal written in the notebook's code cells (in code or in strings)."""
    values = set()
    for cell in cells:
        if cell["cell_type"] == "code":
            for token in re.findall(r"(?<![\w.])\d+(?:\.\d+)?(?:e[-+]?\d+)?", "".join(cell["source"])):
                values.add(abs(float(token)))
    return values


def stored_values(name: str, directory: Path = RESULTS_DIR) -> list[float]:
    """The numeric leaves of a stored result (its ``results`` tree)."""
    def leaves(node):
        if isinstance(node, bool) or node is None or isinstance(node, str):
            return
        if isinstance(node, (int, float)):
            yield abs(float(node))
        elif isinstance(node, dict):
            for value in node.values():
                yield from leaves(value)
        elif isinstance(node, list):
            for value in node:
                yield from leaves(value)
    return list(leaves(json.loads((directory / f"{name}.json").read_text())["results"]))


def matches_stored(written: str, values) -> bool:
    """``written`` is one of ``values`` rounded to the decimals written."""
    decimals = len(written.split(".")[1]) if "." in written else 0
    target = float(written)
    return any(math.isclose(round(v, decimals), target, abs_tol=10 ** -(decimals + 6)) for v in values)


def unbacked_numbers(notebook: dict, results_dir: Path = RESULTS_DIR) -> list[tuple[int, str, str]]:
    """(cell index, number, claim block) for every number stated beside the report without a backing."""
    cells = notebook["cells"]
    code = code_values(cells)
    code_text = "".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    problems = []
    for index, cell in enumerate(cells):
        if cell["cell_type"] != "markdown":
            continue
        source = "".join(cell["source"])
        stored = []
        for name in STORED.findall(source):
            if not (results_dir / f"{name}.json").is_file():
                problems.append((index, name, f"declares docs/results/{name}.json, which does not exist"))
            elif f'load_result("{name}")' not in code_text:
                problems.append((index, name, f"declares {name}.json, but no code cell calls load_result(\"{name}\")"))
            else:
                stored.extend(stored_values(name, results_dir))
        for block in claim_blocks(source):
            for number in numbers_in(block):
                if abs(float(number)) in code or matches_stored(number, stored):
                    continue
                problems.append((index, number, block))
    return problems


def synthetic(markdown: list[str], code: list[str]) -> dict:
    cells = [{"cell_type": "markdown", "source": m} for m in markdown]
    return {"cells": cells + [{"cell_type": "code", "source": c} for c in code]}


def test_planted_typed_number_is_found():
    notebook = synthetic(["The walk reaches 0.87 m/s (report: 0.865 m/s, eq. 14, Table 3)."],
                         ["REPORT_V = 0.865\nassert abs(v - 0.87) < 0.01"])
    assert unbacked_numbers(notebook) == []
    planted = synthetic(["The walk reaches 0.87 m/s and 4.12 m (report: 0.865 m/s, eq. 14, Table 3)."],
                        ["REPORT_V = 0.865\nassert abs(v - 0.87) < 0.01"])
    assert [(i, n) for i, n, _ in unbacked_numbers(planted)] == [(0, "4.12")]


def test_report_number_needs_a_cell_that_holds_it():
    notebook = synthetic(["Ours 12 %, the report's 1.82 m/s."], ["x = 12"])
    assert [n for _, n, _ in unbacked_numbers(notebook)] == ["1.82"]


def test_only_blocks_about_the_report_are_claims():
    notebook = synthetic(["A step of 0.33 m.\n\nThe report gives 3061.", "| run | v |\n|---|---|\n| a | 0.7 |"], [])
    assert [n for _, n, _ in unbacked_numbers(notebook)] == ["3061"]
    table = synthetic(["| run | ours | report |\n|---|---|---|\n| walk | 0.7 | 0.9 |"], ["v = 0.9"])
    assert [n for _, n, _ in unbacked_numbers(table)] == ["0.7"]


def test_references_and_names_are_not_numbers():
    assert numbers_in("eq. 14, Tables 1–3, section 2.3.8, Figures 15 and 16, notebook 05, TABLE1_SLOW_GAIT, "
                      "$q_1$, $x_{k+1}$, q1 (report)") == []
    assert numbers_in("−29 N and 10⁵ N·s/m, 0.69–0.9 m/s") == ["29", "100000", "0.69", "0.9"]
    assert numbers_in("$10^{-3}$ and $10^6$") == ["0.001", "1000000"]


def test_stored_result_backs_its_numbers_at_the_written_precision(tmp_path):
    (tmp_path / "run.json").write_text(json.dumps({"results": {"walk": {"v": 0.3712, "steps": 26}}}))
    marker = "<!-- from: docs/results/run.json -->"
    loads = ['r = load_result("run")']
    good = synthetic([f"{marker} 26 steps at 0.37 m/s (the report never walks)."], loads)
    assert unbacked_numbers(good, tmp_path) == []
    typed = synthetic([f"{marker} 27 steps at 0.371 m/s (the report never walks)."], loads)
    assert [n for _, n, _ in unbacked_numbers(typed, tmp_path)] == ["27"]     # 0.371 is 0.3712 rounded
    unloaded = synthetic([f"{marker} 26 steps (report)."], [])
    assert "no code cell calls" in unbacked_numbers(unloaded, tmp_path)[0][2]
    missing = synthetic(["<!-- from: docs/results/nothing.json --> 26 (report)."], ['load_result("nothing")'])
    assert "does not exist" in unbacked_numbers(missing, tmp_path)[0][2]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_numbers_beside_the_report_are_backed(path):
    problems = unbacked_numbers(json.loads(path.read_text()))
    assert not problems, "\n".join(f"cell {i}: {n!r} in: {b[:160]}" for i, n, b in problems)


def test_stored_result_round_trip_records_date_machine_and_command(tmp_path):
    machine = Machine(uname="Linux box 6.1 #1 SMP x86_64", cores=2, load=(1.5, 1.0, 0.5))
    path = write_result("bench", {"rtf": 1.12, "runs": {"a": [1, 2]}}, argv=["benchmarks/x.py", "--store"],
                        machine=machine, directory=tmp_path)
    assert path == tmp_path / "bench.json"
    stored = load_result("bench", directory=tmp_path)
    assert stored.results == {"rtf": 1.12, "runs": {"a": [1, 2]}}
    assert stored.command == "python benchmarks/x.py --store" and stored.machine == machine
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", stored.date)
    assert "2 cores" in stored.provenance() and "load average 1.50, 1.00, 0.50" in stored.provenance()


def test_stored_result_refuses_bad_names_and_values(tmp_path):
    with pytest.raises(TypeError, match="name"):
        load_result(3, directory=tmp_path)
    for bad in ("", "a/b", "x.json"):
        with pytest.raises(ValueError, match="name"):
            write_result(bad, {}, directory=tmp_path)
    with pytest.raises(TypeError, match="results"):
        write_result("x", [1, 2], directory=tmp_path)
    with pytest.raises(ValueError):      # a NaN is not a stored number
        write_result("x", {"v": float("nan")}, directory=tmp_path)
    with pytest.raises(ValueError, match="no stored result 'missing'"):
        load_result("missing", directory=tmp_path)
