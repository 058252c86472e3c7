"""Grade submitted notebooks: ``python -m bipedlab grade SUB.ipynb ... --out grades.csv [--json results.json]``.

For each submission, :func:`grade_submission`

1. copies the submission's folder to a temporary folder (the other notebooks of the folder left out) and
   executes the copy there, never the original, in its own kernel (nbclient) whose process has an address-
   space cap (``resource.setrlimit(RLIMIT_AS)``, :data:`DEFAULT_MEMORY_BYTES` by default) and whose
   notebook has a wall-clock limit (:data:`DEFAULT_TIME_LIMIT`); a cell that raises does not stop the run
   (the later exercises are still graded) but is listed in the errors;
2. collects the answers that every ``check(key, answer)`` publishes in that kernel
   (:mod:`bipedlab.course.answer_record`; the last answer per key counts);
3. judges them again in a fresh process, ``python -P -m bipedlab.course.judge`` in an empty folder (the
   installed package, not a ``bipedlab`` folder planted next to the submission), under the same memory
   cap: the ✔ the notebook printed is never used;
4. scores the exercises with their weights (:attr:`bipedlab.course.exercises.Exercise.weight`).

Several submissions are graded at once (``workers``, default the usable cores): each one's work happens in
its own kernel and judging process, so the submissions share nothing but the machine.

A submission that crashes, runs out of time, kills its kernel, deletes files of its folder or never calls
``check`` gets a :class:`SubmissionGrade` that says so in its ``problems``, and grading goes on.
:func:`write_csv` writes one row per submission, :func:`gradescope_results` Gradescope's ``results.json``.
"""
from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bipedlab.config import default_workers
from bipedlab.course.answer_record import GRADING_ENV, MIME_TYPE, AnswerRecord
from bipedlab.course.exercises import CORRECT, exercises
from bipedlab.course.judge import TIMED_OUT
from bipedlab.validation import positive_int, real_number

DEFAULT_TIME_LIMIT = 300.0
"""[s] wall-clock limit per submission's notebook, kernel start included (the course notebooks take 1-4 min
on their fast path)."""
DEFAULT_MEMORY_BYTES = 4 * 2**30
"""Address-space cap of the kernel and of the judge (4 GiB; a kernel that has run notebook 05 maps about 1 GiB)."""
ANSWER_SECONDS = 120.0
"""[s] limit for judging one answer (the slowest reference, 06.pd_push's push threshold, takes about 30 s)."""
NOT_CHECKED = "not checked"
"""Status of an expected exercise whose ``check`` the submission never called."""

TIMED_OUT_PROBLEM = "timed out"
KERNEL_DIED = "kernel died"
NO_CHECK = "never called check"


@dataclass(frozen=True)
class ExerciseGrade:
    """One exercise of one submission: the judge's status and message, the points earned and possible."""

    key: str
    status: str
    message: str
    score: float
    max_score: float


@dataclass(frozen=True)
class SubmissionGrade:
    """The grade of one submitted notebook. ``problems`` labels what went wrong with the run (timed out,
    kernel died, never called check, deleted files, unreadable notebook); ``errors`` are the cells that
    raised, one line each."""

    file: str
    exercises: tuple[ExerciseGrade, ...]
    seconds: float
    problems: tuple[str, ...]
    errors: tuple[str, ...]

    @property
    def score(self) -> float:
        return sum(e.score for e in self.exercises)

    @property
    def max_score(self) -> float:
        return sum(e.max_score for e in self.exercises)

    def status_of(self, key: str) -> str:
        return next(e.status for e in self.exercises if e.key == key)


@dataclass(frozen=True)
class Execution:
    """What running a submission gave: the answer records in output order, the errors and problems."""

    records: tuple[AnswerRecord, ...]
    keys_in_source: frozenset[str]
    seconds: float
    problems: tuple[str, ...]
    errors: tuple[str, ...]


def expected_exercises(selection: str) -> list[str]:
    """The exercise keys named by ``selection``: comma-separated keys ("01.jacobian_entry") or notebook
    numbers ("01" = all its exercises)."""
    known = [e.key for e in exercises()]
    keys: list[str] = []
    for item in (part.strip() for part in selection.split(",")):
        matched = [k for k in known if k == item or k.split(".")[0] == item]
        if not matched:
            raise ValueError(f"exercises: {item!r} is neither an exercise key nor a notebook number; the keys "
                             f"are {known}")
        keys += [k for k in matched if k not in keys]
    return keys


def _memory_limiter(memory_bytes: int):
    def limit() -> None:  # runs in the child between fork and exec
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))

    return limit


def _copy_folder(submission: Path, workdir: Path) -> Path:
    """Copy the submission's folder into ``workdir`` without the other notebooks; returns the copy's path."""
    def ignore(folder, names):
        return [n for n in names if n in (".ipynb_checkpoints", "__pycache__", ".git")
                or (n.endswith(".ipynb") and Path(folder, n).resolve() != submission.resolve())]

    copy = workdir / "submission"
    shutil.copytree(submission.parent, copy, ignore=ignore, symlinks=True)
    return copy


def _files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() or p.is_symlink()}


def _cell_error(index: int, outputs) -> str | None:
    for out in outputs:
        if out.get("output_type") == "error":
            return f"cell {index + 1}: {out.get('ename')}: {str(out.get('evalue', ''))[:200]}"
    return None


def _cancel_leftover_tasks() -> None:
    """Cancel what nbclient left running on this thread's event loop (the output poll of a kernel that
    died): in a worker thread the loop is dropped with the thread, and a pending task would be reported
    ("Task was destroyed but it is pending") long after its submission."""
    import asyncio

    from jupyter_core.utils import ensure_event_loop

    loop = ensure_event_loop()
    if loop.is_running():  # pragma: no cover - called from inside a running loop: leave it to its owner
        return
    pending = [task for task in asyncio.all_tasks(loop) if not task.done()]
    for task in pending:
        task.cancel()
    if pending:
        loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))


def execute_submission(submission: Path, workdir: Path, time_limit: float, memory_bytes: int) -> Execution:
    """Run a copy of ``submission`` in ``workdir`` (see the module docstring) and collect its answer records."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    start = time.monotonic()
    problems: list[str] = []
    errors: list[str] = []
    try:
        notebook = nbformat.read(submission, as_version=4)
    except Exception as exc:  # noqa: BLE001 - not a notebook: a labelled row
        return Execution((), frozenset(), 0.0, (f"unreadable notebook: {type(exc).__name__}: {exc}",), ())
    known = {e.key for e in exercises()}
    source = "\n".join(c.source for c in notebook.cells if c.cell_type == "code")
    keys_in_source = frozenset(k for k in known if k in source)
    folder = _copy_folder(submission, workdir)
    before = _files(folder)
    env = {**os.environ, GRADING_ENV: "1"}
    client = NotebookClient(notebook, kernel_name="python3", allow_errors=True, shutdown_kernel="immediate",
                            resources={"metadata": {"path": str(folder)}})
    try:
        # the kernel process's own stdout/stderr carry only its start-up warnings (a cell's output comes
        # over the kernel's messages): kept off the lecturer's terminal
        with client.setup_kernel(env=env, cwd=str(folder), preexec_fn=_memory_limiter(memory_bytes),
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL):
            for index, cell in enumerate(notebook.cells):
                if cell.cell_type != "code":
                    continue
                remaining = time_limit - (time.monotonic() - start)
                if remaining <= 0:
                    problems.append(f"{TIMED_OUT_PROBLEM} after {time_limit:g} s (before cell {index + 1})")
                    break
                client.timeout = max(1, int(remaining))
                try:
                    client.execute_cell(cell, index)
                except CellTimeoutError:
                    problems.append(f"{TIMED_OUT_PROBLEM} after {time_limit:g} s (in cell {index + 1})")
                    break
                error = _cell_error(index, cell.get("outputs", []))
                if error:
                    errors.append(error)
    except DeadKernelError:
        problems.append(f"{KERNEL_DIED} (e.g. it exited, or hit the memory cap of {memory_bytes / 2**30:g} GiB)")
    except Exception as exc:  # noqa: BLE001 - e.g. the kernel did not start: a labelled row, grading goes on
        problems.append(f"kernel failed: {type(exc).__name__}: {str(exc)[:200]}")
    _cancel_leftover_tasks()
    deleted = sorted(before - _files(folder)) if folder.exists() else ["the whole folder"]
    if deleted:
        problems.append(f"deleted files in its folder: {', '.join(deleted[:5])}{' ...' if len(deleted) > 5 else ''}")
    records = []
    for cell in notebook.cells:
        for out in cell.get("outputs", []) if cell.cell_type == "code" else []:
            record = AnswerRecord.from_json(out.get("data", {}).get(MIME_TYPE)) if out.get("output_type") == "display_data" else None
            if record is not None:
                records.append(record)
    if not records and not any(p.startswith(TIMED_OUT_PROBLEM) or p.startswith(KERNEL_DIED) for p in problems):
        problems.append(NO_CHECK)
    return Execution(tuple(records), keys_in_source, time.monotonic() - start, tuple(problems), tuple(errors))


def judge_answers(records: list[AnswerRecord], workdir: Path, memory_bytes: int,
                  answer_seconds: float = ANSWER_SECONDS) -> dict[str, tuple[str, str]]:
    """key -> (status, message) for the last record of every key, judged in a fresh process."""
    last = {r.key: r for r in records}
    if not last:
        return {}
    judge_dir = workdir / "judge"
    judge_dir.mkdir()
    records_path, verdicts_path = judge_dir / "records.json", judge_dir / "verdicts.jsonl"
    records_path.write_text(json.dumps([r.to_json() for r in last.values()]))
    import bipedlab

    # the package this grader runs, whatever the submission's folder holds; -P: no cwd on sys.path
    package_root = str(Path(bipedlab.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [package_root, os.environ.get("PYTHONPATH")]))}
    env.pop(GRADING_ENV, None)
    total = answer_seconds * len(last) + 60
    outcome = None
    try:
        subprocess.run([sys.executable, "-P", "-m", "bipedlab.course.judge", str(records_path), str(verdicts_path),
                        "--answer-seconds", str(answer_seconds)], cwd=judge_dir, env=env, timeout=total,
                       preexec_fn=_memory_limiter(memory_bytes), capture_output=True, check=True)
    except subprocess.TimeoutExpired:
        outcome = (TIMED_OUT, f"the judge ran out of time ({total:g} s)")
    except subprocess.CalledProcessError as exc:
        tail = exc.stderr.decode(errors="replace").strip().splitlines()[-1:] or [""]
        outcome = ("unreadable", f"the judge failed (exit {exc.returncode}): {tail[0][:200]}")
    verdicts = {}
    lines = verdicts_path.read_text().splitlines() if verdicts_path.exists() else []
    for key, line in zip(last, lines):
        verdict = json.loads(line)
        if verdict.get("key") == key:
            verdicts[key] = (str(verdict["status"]), str(verdict["message"]))
    for key in last:
        verdicts.setdefault(key, outcome or ("unreadable", "no verdict from the judge"))
    return verdicts


def grade_submission(submission: str | os.PathLike, expected: list[str] | None = None, *,
                     time_limit: float = DEFAULT_TIME_LIMIT,
                     memory_bytes: int = DEFAULT_MEMORY_BYTES) -> SubmissionGrade:
    """Execute, judge and score one submitted notebook. ``expected`` are the exercise keys it is graded on
    (default: those its code cells name); a missing one scores 0 as "not checked"."""
    time_limit = real_number(time_limit, "time_limit", low=1.0)
    memory_bytes = positive_int(memory_bytes, "memory_bytes")
    path = Path(submission)
    if not path.is_file():
        raise ValueError(f"submission: {str(path)!r} is not a file")
    by_key = {e.key: e for e in exercises()}
    with tempfile.TemporaryDirectory(prefix="bipedlab-grade-") as tmp:
        run = execute_submission(path, Path(tmp), time_limit, memory_bytes)
        verdicts = judge_answers(list(run.records), Path(tmp), memory_bytes)
    keys = list(expected) if expected is not None else sorted(run.keys_in_source | set(verdicts))
    grades = []
    for key in keys:
        weight = by_key[key].weight
        status, message = verdicts.get(key, (NOT_CHECKED, "check was not called for this exercise"))
        grades.append(ExerciseGrade(key, status, message, weight if status == CORRECT else 0.0, weight))
    return SubmissionGrade(str(path), tuple(grades), run.seconds, run.problems, run.errors)


def grade(submissions: list[str], expected: list[str] | None = None, *, time_limit: float = DEFAULT_TIME_LIMIT,
          memory_bytes: int = DEFAULT_MEMORY_BYTES, workers: int | None = None, progress=None) -> list[SubmissionGrade]:
    """Grade every submission on the same exercises: ``expected``, or the union of the keys that the
    submissions' code cells name (so a student who deletes a check cell still has it counted).

    ``workers`` submissions are graded at a time (default: the usable cores, :func:`bipedlab.config.default_workers`;
    the threads only wait for kernels and judges, which are processes). The grades come back in the order of
    ``submissions``; ``progress(grade)`` is called as each one finishes."""
    workers = default_workers() if workers is None else positive_int(workers, "workers", high=256)
    if expected is None:
        import nbformat

        known = [e.key for e in exercises()]
        found: set[str] = set()
        for sub in submissions:
            try:
                source = "\n".join(c.source for c in nbformat.read(sub, as_version=4).cells if c.cell_type == "code")
            except Exception:  # noqa: BLE001 - reported by grade_submission
                continue
            found |= {k for k in known if k in source}
        expected = [k for k in known if k in found]

    def one(sub):
        return grade_submission(sub, expected, time_limit=time_limit, memory_bytes=memory_bytes)

    results: list[SubmissionGrade | None] = [None] * len(submissions)
    with ThreadPoolExecutor(max_workers=max(1, min(workers, len(submissions)))) as pool:
        futures = {pool.submit(one, sub): index for index, sub in enumerate(submissions)}
        for future in as_completed(futures):
            result = future.result()
            if progress is not None:
                progress(result)
            results[futures[future]] = result
    return results


def csv_rows(grades: list[SubmissionGrade]) -> list[dict[str, Any]]:
    """One row per submission: file, each exercise's status, score, max_score, seconds, problems, errors."""
    keys = [e.key for e in grades[0].exercises] if grades else []
    return [{"file": g.file, **{k: g.status_of(k) for k in keys}, "score": f"{g.score:g}",
             "max_score": f"{g.max_score:g}", "seconds": f"{g.seconds:.1f}", "problems": "; ".join(g.problems),
             "errors": "; ".join(g.errors)} for g in grades]


def write_csv(grades: list[SubmissionGrade], path: str | os.PathLike) -> None:
    rows = csv_rows(grades)
    fields = list(rows[0]) if rows else ["file", "score", "max_score", "seconds", "problems", "errors"]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)


def gradescope_results(grade_: SubmissionGrade) -> dict[str, Any]:
    """Gradescope's ``results.json`` for one submission (score, execution_time, output, one test per exercise)."""
    by_key = {e.key: e for e in exercises()}
    output = "\n".join([*grade_.problems, *grade_.errors])
    return {
        "score": grade_.score,
        "execution_time": round(grade_.seconds, 1),
        "output": output,
        "tests": [{"name": f"{e.key}: {by_key[e.key].task}", "score": e.score, "max_score": e.max_score,
                   "status": "passed" if e.status == CORRECT else "failed", "output": f"{e.status}: {e.message}"}
                  for e in grade_.exercises],
    }


def write_gradescope(grades: list[SubmissionGrade], path: str) -> list[str]:
    """Write Gradescope's results.json: ``path`` itself for one submission; with several, ``path`` must
    contain ``{name}`` (the notebook's file name without .ipynb). Returns the paths written."""
    if len(grades) > 1 and "{name}" not in path:
        raise ValueError(f"json: {len(grades)} submissions need a path with {{name}} in it (one results.json "
                         f"per submission), got {path!r}")
    written = []
    for g in grades:
        target = path.replace("{name}", re.sub(r"\.ipynb$", "", Path(g.file).name))
        Path(target).write_text(json.dumps(gradescope_results(g), indent=1) + "\n")
        written.append(target)
    return written


__all__ = ["ANSWER_SECONDS", "DEFAULT_MEMORY_BYTES", "DEFAULT_TIME_LIMIT", "NOT_CHECKED", "Execution",
           "ExerciseGrade", "SubmissionGrade", "csv_rows", "execute_submission", "expected_exercises", "grade",
           "grade_submission", "gradescope_results", "judge_answers", "write_csv", "write_gradescope"]
