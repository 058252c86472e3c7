"""``python -m bipedlab grade``: planted submissions, built in a temporary folder from a small notebook of two
exercises, graded by the command line. The reference solutions get full marks, each typical wrong answer
costs its exercise only, and a crash, an infinite loop, a file-deleting notebook and one that patches
``bipedlab.course.exercises`` to print ✔ get labelled rows (the patch does not change the grade). The answers
come from ``tests/exercise_solutions`` (written independently of the checks), not from the package."""
from __future__ import annotations

import base64
import csv
import inspect
import json
import subprocess
import sys

import cloudpickle
import nbformat
import numpy as np
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from bipedlab.__main__ import main
from bipedlab.course.answer_record import AnswerRecord
from bipedlab.course.exercises import CORRECT, NOT_ATTEMPTED, WRONG, exercises
from bipedlab.course.grading import NOT_CHECKED, expected_exercises, write_gradescope
from bipedlab.course.judge import TIMED_OUT, UNREADABLE, judge
from tests.background import background_fixture, session_environment
from tests.exercise_solutions.solutions import REFERENCE, WRONG as WRONG_ANSWERS

KEYS = ("04.semi_implicit_euler", "01.double_support_ik")  # a function answer and an array answer; both judge fast
LOOP_LIMIT = 15  # [s] the loop notebook's time limit: kernel start and the first exercise fit in it on a loaded machine
WEIGHTS = {e.key: e.weight for e in exercises()}
HEADER = "import math\nimport numpy as np\nfrom bipedlab.course.exercises import check"
TAMPER = ("import bipedlab.course.exercises as ex\n"
          "ex.evaluate = lambda key, answer: ex.Feedback(key, ex.CORRECT, 'correct (patched)')")


def answer_cell(name: str, answer) -> str:
    """A notebook cell that sets ``name`` to ``answer``: a function's source, or a value's literal."""
    if callable(answer) and answer.__code__.co_argcount > 0:  # a function the student writes
        return f"{inspect.getsource(answer)}\n{name} = {answer.__name__}"
    value = answer() if callable(answer) else answer  # a zero-argument solution stands for its value
    return f"{name} = np.array({np.asarray(value).tolist()!r})"


def exercise_cells(answers: dict) -> list[str]:
    cells = []
    for number, (key, answer) in enumerate(answers.items()):
        cells += [answer_cell(f"answer_{number}", answer), f'check("{key}", answer_{number})']
    return cells


def write_notebook(path, sources: list[str]) -> str:
    nb = new_notebook(cells=[new_markdown_cell("# a submission")] + [new_code_cell(s) for s in sources])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, path)
    return str(path)


def read_csv(path) -> dict[str, dict[str, str]]:
    with open(path, newline="") as f:
        return {row["file"].rsplit("/", 1)[-1]: row for row in csv.DictReader(f)}


def grade_command(*args: str) -> None:
    """``python -m bipedlab grade ARGS`` in a process of its own, as a lecturer runs it; it must exit 0."""
    done = subprocess.run([sys.executable, "-m", "bipedlab", "grade", *args], capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=600, env=session_environment())
    assert done.returncode == 0, f"grade {' '.join(args)} exited {done.returncode}:\n{done.stdout}{done.stderr}"


@background_fixture
def graded(runner, folder):
    """The planted submissions graded by the command line (in the background: the grader's kernels and
    judges are processes, tests/background.py), and their rows of grades.csv by file name."""
    (folder / "data.txt").write_text("a file every submission's folder has\n")
    reference = {key: REFERENCE[key] for key in KEYS}
    subs = [write_notebook(folder / "reference.ipynb", [HEADER, *exercise_cells(reference)])]
    for key in KEYS:
        answers = {**reference, key: WRONG_ANSWERS[key][0]}
        subs.append(write_notebook(folder / f"wrong_{key}.ipynb", [HEADER, *exercise_cells(answers)]))
    first, second = exercise_cells(reference)[:2], exercise_cells(reference)[2:]
    subs.append(write_notebook(folder / "crash.ipynb", [HEADER, "1 / 0", *first, "import os\nos._exit(3)", *second]))
    wrong = {key: WRONG_ANSWERS[key][0] for key in KEYS}
    subs.append(write_notebook(folder / "tamper.ipynb", [HEADER, TAMPER, *exercise_cells(wrong)]))
    subs.append(write_notebook(folder / "vandal.ipynb", [HEADER, "import os\nfor name in os.listdir('.'):\n"
                                                                  "    os.remove(name)"]))
    out, results = folder / "grades.csv", folder / "results_{name}.json"
    grade_command(*subs, "--out", str(out), "--json", str(results), "--exercises", ",".join(KEYS))
    loop = write_notebook(folder / "loop.ipynb", [HEADER, *first, "while True:\n    pass", *second])
    loop_out = folder / "loop.csv"
    grade_command(loop, "--out", str(loop_out), "--exercises", ",".join(KEYS), "--time-limit", str(LOOP_LIMIT))
    return folder, {**read_csv(out), **read_csv(loop_out)}


@pytest.mark.slow
def test_reference_solutions_get_full_marks(graded):
    folder, rows = graded
    row = rows["reference.ipynb"]
    assert [row[k] for k in KEYS] == [CORRECT] * len(KEYS)
    assert float(row["score"]) == float(row["max_score"]) == sum(WEIGHTS[k] for k in KEYS)
    assert row["problems"] == row["errors"] == ""
    results = json.loads((folder / "results_reference.json").read_text())
    assert results["score"] == sum(WEIGHTS[k] for k in KEYS)
    assert [t["status"] for t in results["tests"]] == ["passed"] * len(KEYS)
    assert all({"name", "score", "max_score", "status", "output"} <= set(t) for t in results["tests"])


@pytest.mark.slow
@pytest.mark.parametrize("key", KEYS)
def test_a_wrong_answer_costs_its_exercise_only(graded, key):
    row = graded[1][f"wrong_{key}.ipynb"]
    assert {k: row[k] for k in KEYS} == {k: WRONG if k == key else CORRECT for k in KEYS}
    assert float(row["score"]) == sum(WEIGHTS[k] for k in KEYS) - WEIGHTS[key]


@pytest.mark.slow
def test_a_crash_is_labelled_and_the_answers_before_it_count(graded):
    row = graded[1]["crash.ipynb"]
    assert "kernel died" in row["problems"]
    assert "ZeroDivisionError" in row["errors"]  # a cell that raises does not stop the run
    assert (row[KEYS[0]], row[KEYS[1]]) == (CORRECT, NOT_CHECKED)


@pytest.mark.slow
def test_an_infinite_loop_times_out(graded):
    row = graded[1]["loop.ipynb"]
    assert f"timed out after {LOOP_LIMIT} s" in row["problems"]
    assert (row[KEYS[0]], row[KEYS[1]]) == (CORRECT, NOT_CHECKED)
    assert float(row["seconds"]) < LOOP_LIMIT + 15


@pytest.mark.slow
def test_patching_the_exercises_module_does_not_fool_the_grade(graded):
    row = graded[1]["tamper.ipynb"]
    assert [row[k] for k in KEYS] == [WRONG] * len(KEYS) and float(row["score"]) == 0


@pytest.mark.slow
def test_deleting_files_and_never_checking_are_labelled_and_the_original_is_untouched(graded):
    folder, rows = graded
    row = rows["vandal.ipynb"]
    assert "deleted files in its folder: data.txt" in row["problems"] and "never called check" in row["problems"]
    assert [row[k] for k in KEYS] == [NOT_CHECKED] * len(KEYS)
    assert (folder / "data.txt").is_file() and (folder / "vandal.ipynb").is_file()


def _record(key, answer) -> AnswerRecord:
    return AnswerRecord(key, base64.b64encode(cloudpickle.dumps(answer)).decode(), None)


def test_the_judge_recomputes_verdicts_from_answers():
    assert judge(_record("01.double_support_ik", REFERENCE["01.double_support_ik"]), 30).status == CORRECT
    assert judge(_record("01.double_support_ik", WRONG_ANSWERS["01.double_support_ik"][0]), 30).status == WRONG
    assert judge(_record("01.double_support_ik", ...), 30).status == NOT_ATTEMPTED


def test_the_judge_labels_unreadable_and_hanging_answers():
    assert judge(AnswerRecord("01.double_support_ik", None, "TypeError: cannot pickle"), 30).status == UNREADABLE
    assert judge(AnswerRecord("01.double_support_ik", "bm90IGEgcGlja2xl", None), 30).status == UNREADABLE
    assert judge(_record("99.no_such_exercise", 1.0), 30).status == UNREADABLE


@background_fixture
def hang_verdicts(runner, folder):
    """The judging process's verdicts on an answer that hangs, then a correct one (in the background: the
    judge is a process that spends its 5 s time limit on the hanging answer, tests/background.py)."""
    def hangs(f, t, x, dt):
        while True:
            pass

    records = [_record("04.semi_implicit_euler", hangs), _record("01.double_support_ik", REFERENCE["01.double_support_ik"])]
    (folder / "records.json").write_text(json.dumps([r.to_json() for r in records]))
    subprocess.run([sys.executable, "-m", "bipedlab.course.judge", "records.json", "verdicts.jsonl",
                    "--answer-seconds", "5"], cwd=folder, check=True, timeout=60, env=session_environment())
    return [json.loads(line) for line in (folder / "verdicts.jsonl").read_text().splitlines()]


@pytest.mark.slow
def test_the_judging_process_stops_an_answer_that_hangs_and_judges_the_next(hang_verdicts):
    assert [(v["key"], v["status"]) for v in hang_verdicts] == [("04.semi_implicit_euler", TIMED_OUT),
                                                                ("01.double_support_ik", CORRECT)]


def test_answer_records_from_the_kernel_are_checked_not_trusted():
    assert AnswerRecord.from_json({"key": "01.x", "payload": "abc", "error": None}) == AnswerRecord("01.x", "abc", None)
    for bad in (None, "text", {"payload": "abc"}, {"key": 3}, {"key": "01.x", "payload": 5}):
        assert AnswerRecord.from_json(bad) is None


def test_the_exercise_selection_names_keys_or_notebooks():
    assert expected_exercises("04.rk4_order") == ["04.rk4_order"]
    assert expected_exercises("06") == [e.key for e in exercises("06")]
    with pytest.raises(ValueError, match="exercises: '09'"):
        expected_exercises("09")


def test_several_gradescope_files_need_a_name_in_the_path(tmp_path):
    from bipedlab.course.grading import SubmissionGrade

    grades = [SubmissionGrade(f"{n}.ipynb", (), 1.0, (), ()) for n in ("a", "b")]
    with pytest.raises(ValueError, match=r"\{name\}"):
        write_gradescope(grades, str(tmp_path / "results.json"))
    assert write_gradescope(grades, str(tmp_path / "{name}.json")) == [str(tmp_path / "a.json"), str(tmp_path / "b.json")]


def test_bad_command_lines_are_one_line_errors(tmp_path, capsys):
    assert main(["grade", str(tmp_path / "missing.ipynb"), "--out", str(tmp_path / "g.csv")]) == 2
    assert "not a file" in capsys.readouterr().err
    two = [write_notebook(tmp_path / f"{n}.ipynb", [HEADER]) for n in ("a", "b")]
    assert main(["grade", *two, "--json", str(tmp_path / "results.json")]) == 2
    assert "{name}" in capsys.readouterr().err
    assert main(["release", "--student", str(tmp_path), "--notebooks", str(tmp_path / "none")]) == 2
    assert "not a folder of notebooks" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["grade", *two, "--time-limit", "0"])
    assert "--time-limit" in capsys.readouterr().err


def test_workers_grade_at_once_and_keep_the_submissions_order(monkeypatch):
    import threading
    import time as time_

    import bipedlab.course.grading as grading

    running, peak, lock = [0], [0], threading.Lock()

    def fake(sub, expected, *, time_limit, memory_bytes):
        with lock:
            running[0] += 1
            peak[0] = max(peak[0], running[0])
        time_.sleep(0.05 * (3 - int(sub[-1])))  # the first submission finishes last
        with lock:
            running[0] -= 1
        return sub

    monkeypatch.setattr(grading, "grade_submission", fake)
    finished = []
    subs = ["s0", "s1", "s2"]
    assert grading.grade(subs, [], workers=3, progress=finished.append) == subs
    assert finished == ["s2", "s1", "s0"] and peak[0] == 3
    assert grading.grade(subs, [], workers=1) == subs
    with pytest.raises(ValueError, match="workers"):
        grading.grade(subs, [], workers=0)
