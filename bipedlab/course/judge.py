"""The judging process of the grader: recompute the verdicts of a submission's answers from the package.

``python -m bipedlab.course.judge RECORDS.json VERDICTS.jsonl [--answer-seconds S]`` reads the answer
records (:class:`bipedlab.course.answer_record.AnswerRecord`, as JSON) that a graded kernel published,
unpickles each answer and judges it with :func:`bipedlab.course.exercises.evaluate` of the package as
installed: this process imports it fresh, after the submission's kernel has gone, so nothing the
notebook patched at runtime is here. It writes one JSON line per answer as soon as it is judged
(:class:`JudgedAnswer`), so an answer that hangs costs only itself and the ones after it.

The grader (:mod:`bipedlab.course.grading`) starts it with the memory cap of the kernel and an overall
time limit. A function answer still runs here, when the judge calls it: see docs/lecturers.md for what
that leaves open.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
from dataclasses import asdict, dataclass

from bipedlab.course.answer_record import AnswerRecord

UNREADABLE = "unreadable"
"""Status of an answer that the kernel could not serialise or the judge could not unpickle."""
TIMED_OUT = "timed out"
"""Status of an answer whose judging took longer than the per-answer limit."""


@dataclass(frozen=True)
class JudgedAnswer:
    """The verdict on one recorded answer: ``status`` is one of the :class:`~bipedlab.course.exercises.Feedback`
    statuses, :data:`UNREADABLE` or :data:`TIMED_OUT`."""

    key: str
    status: str
    message: str


class _AnswerTimeout(BaseException):
    """Raised by the alarm in the middle of a student's function: a BaseException, so that ``evaluate``
    (which reports an ``Exception`` of the student's code as a wrong answer) lets it through."""


def _raise_timeout(signum, frame):
    raise _AnswerTimeout


def judge(record: AnswerRecord, answer_seconds: float) -> JudgedAnswer:
    """Unpickle and judge one answer, within ``answer_seconds`` of wall-clock time."""
    from bipedlab.course.exercises import evaluate, exercises

    if record.key not in {e.key for e in exercises()}:
        return JudgedAnswer(record.key, UNREADABLE, "not an exercise of the installed package")
    if record.payload is None:
        return JudgedAnswer(record.key, UNREADABLE, f"the answer could not be sent to the grader ({record.error})")
    signal.signal(signal.SIGALRM, _raise_timeout)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGALRM})  # a mask inherited from the grader would hold it
    signal.setitimer(signal.ITIMER_REAL, answer_seconds)
    try:
        try:
            answer = record.answer()
        except Exception as exc:  # noqa: BLE001 - e.g. a class the judge cannot import
            return JudgedAnswer(record.key, UNREADABLE, f"the answer could not be read ({type(exc).__name__}: {exc})")
        feedback = evaluate(record.key, answer)
        return JudgedAnswer(record.key, feedback.status, feedback.message)
    except _AnswerTimeout:
        return JudgedAnswer(record.key, TIMED_OUT, f"judging the answer took more than {answer_seconds:g} s")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bipedlab.course.judge", description=__doc__.splitlines()[0])
    parser.add_argument("records", help="JSON list of answer records")
    parser.add_argument("verdicts", help="JSON-lines file to write, one verdict per line")
    parser.add_argument("--answer-seconds", type=float, default=120.0, help="time limit per answer [s]")
    args = parser.parse_args(argv)
    with open(args.records) as f:
        records = [AnswerRecord.from_json(item) for item in json.load(f)]
    with open(args.verdicts, "w") as out:
        for record in records:
            print(json.dumps(asdict(judge(record, args.answer_seconds))), file=out, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
