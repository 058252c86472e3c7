"""python -m bipedlab: the walk command prints metrics and writes a GIF; --help is useful."""
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402
from PIL import Image  # noqa: E402

from bipedlab.__main__ import main  # noqa: E402


def test_walk_prints_metrics_and_writes_gif(tmp_path, capsys):
    out = tmp_path / "w.gif"
    code = main(["walk", "--steps", "3", "--out", str(out), "--skip", "40", "--dpi", "40"])
    text = capsys.readouterr().out
    assert code == 0
    for key in ("mean velocity [m/s]", "distance [m]", "effort", "cost of transport", "steps", "status"):
        assert key in text
    assert "completed" in text
    assert "real-time factor" in text
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames > 5


def test_walk_without_animation(tmp_path, capsys):
    assert main(["walk", "--steps", "2", "--out", "none"]) == 0
    assert "wrote" not in capsys.readouterr().out
    assert not list(tmp_path.iterdir())


def test_help(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    assert "walk" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["walk", "--help"])
    text = capsys.readouterr().out
    assert "--steps" in text and "--out" in text and "--skip" in text


def test_no_command_prints_help(capsys):
    assert main([]) == 0
    assert "walk" in capsys.readouterr().out


def test_bad_arguments_exit_with_usage(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["walk", "--steps", "0"])
    assert exit_info.value.code == 2
    assert "positive integer" in capsys.readouterr().err


def test_module_help_subprocess():
    result = subprocess.run([sys.executable, "-m", "bipedlab", "--help"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    assert "walk" in result.stdout
