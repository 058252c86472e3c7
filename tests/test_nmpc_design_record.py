"""WalkingNMPC's docstring is a reference of every option, and its design record (docs/walking_nmpc.md) names
things that exist: the result files it cites, the constants and options it discusses. Text checks only, no
solve (well under a second)."""
import inspect
import re
from pathlib import Path

from bipedlab.continuous import actuator, params, plant, touchdown
from bipedlab.controllers import casadi_compile, nmpc, scheduled_contact

REPO = Path(__file__).resolve().parents[1]
RECORD = REPO / "docs" / "walking_nmpc.md"
# where the record's bare constant names live (nmpc imports most of them, but not all under the same name)
CONSTANT_HOMES = (nmpc, touchdown, actuator, params, plant, scheduled_contact, casadi_compile)


def walking_options() -> list[str]:
    return [name for name in inspect.signature(nmpc.WalkingNMPC.__init__).parameters if name != "self"]


def test_walking_nmpc_docstring_names_every_option_and_points_to_the_record():
    doc = nmpc.WalkingNMPC.__doc__
    missing = [name for name in walking_options() if f"``{name}``" not in doc]
    assert missing == [], f"WalkingNMPC's docstring has no entry for {missing}"
    assert "docs/walking_nmpc.md" in doc
    assert RECORD.is_file()


def test_design_record_cites_result_files_that_exist():
    text = RECORD.read_text(encoding="utf-8")
    cited = sorted(set(re.findall(r"docs/results/[\w.-]+\.json", text)))
    assert cited, "the record names no stored result"
    assert [name for name in cited if not (REPO / name).is_file()] == []


def test_design_record_names_constants_and_options_that_exist():
    """A constant renamed or an option removed in nmpc.py must not leave the record pointing at nothing."""
    text = RECORD.read_text(encoding="utf-8")
    constants = set(re.findall(r"`([A-Z][A-Z0-9]*(?:_[A-Z0-9]+)+)`", text))
    assert "STEADY_MAX_ITER" in constants and "LAGGED_DRIVES" in constants
    unknown = sorted(c for c in constants if not any(hasattr(home, c) for home in CONSTANT_HOMES))
    assert unknown == [], f"docs/walking_nmpc.md names constants that do not exist: {unknown}"
    # the option names in the section headings are WalkingNMPC options (or nmpc constants)
    headings = re.findall(r"^#+ .*$", text, flags=re.M)
    named = {name for heading in headings for name in re.findall(r"`([a-z][a-z0-9_]*)`", heading)}
    assert {"w_a", "held_rate_drop", "steady_max_iter"} <= named
    assert sorted(named - set(walking_options())) == []
