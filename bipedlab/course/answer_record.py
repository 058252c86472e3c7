"""The answer record that :func:`bipedlab.course.exercises.check` emits while a notebook is being graded.

``python -m bipedlab grade`` runs each submission in a kernel whose environment has
``BIPEDLAB_GRADING=1``. There every ``check(key, answer)`` also publishes one ``display_data`` output of
the custom MIME type :data:`MIME_TYPE`: the exercise key and the answer itself, serialised with
cloudpickle (a function defined in the notebook travels by value, with the globals it uses). The grader
does not trust the ✔ the kernel printed: it sends these answers to a fresh judging process
(:mod:`bipedlab.course.judge`) that imports the installed package and recomputes every verdict, so a
notebook that patches ``bipedlab.course.exercises`` at runtime changes only what it prints.

Outside grading (the variable unset, as for every student) nothing is published: JupyterLab would show
"no renderer" for the unknown MIME type.
"""
from __future__ import annotations

import base64
import os
from dataclasses import dataclass
from typing import Any

GRADING_ENV = "BIPEDLAB_GRADING"
"""Environment variable the grader sets (to "1") in the kernel of a submission."""
MIME_TYPE = "application/vnd.bipedlab.answer+json"


@dataclass(frozen=True)
class AnswerRecord:
    """One ``check`` call seen in a graded notebook: the key and the serialised answer (base64 cloudpickle),
    or ``error`` (why the answer could not be serialised, e.g. it holds an open file) and no payload."""

    key: str
    payload: str | None
    error: str | None

    def to_json(self) -> dict[str, Any]:
        return {"key": self.key, "payload": self.payload, "error": self.error}

    @classmethod
    def from_json(cls, data: Any) -> AnswerRecord | None:
        """The record in ``data`` (one output's MIME bundle entry), or None when it is not a well-formed
        record: the kernel is the student's, so its outputs are checked, not trusted."""
        if not isinstance(data, dict) or not isinstance(data.get("key"), str):
            return None
        payload, error = data.get("payload"), data.get("error")
        if not isinstance(payload, (str, type(None))) or not isinstance(error, (str, type(None))):
            return None
        return cls(data["key"], payload, error)

    def answer(self) -> Any:
        """The answer, unpickled (this runs code chosen by the submission: call it in the judging process)."""
        import cloudpickle

        return cloudpickle.loads(base64.b64decode(self.payload))


def grading() -> bool:
    """True inside a kernel started by the grader."""
    return os.environ.get(GRADING_ENV) == "1"


def publish(key: str, answer: Any) -> None:
    """Publish the record of ``check(key, answer)`` as a display_data output (only while grading)."""
    if not grading():
        return
    import cloudpickle
    from IPython.display import display

    try:
        record = AnswerRecord(key, base64.b64encode(cloudpickle.dumps(answer)).decode("ascii"), None)
    except Exception as exc:  # noqa: BLE001 - an unpicklable answer is graded as such, the notebook goes on
        record = AnswerRecord(key, None, f"{type(exc).__name__}: {str(exc)[:200]}")
    display({MIME_TYPE: record.to_json()}, raw=True)


__all__ = ["GRADING_ENV", "MIME_TYPE", "AnswerRecord", "grading", "publish"]
