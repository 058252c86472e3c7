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


# --------------------------------------------------------------------------- bad input, before any simulation


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail loudly if the walk starts: every bad argument must be refused before simulating."""
    import importlib

    def boom(*args, **kwargs):
        raise AssertionError("the simulation started")

    monkeypatch.setattr(importlib.import_module("bipedlab.simulation.hybrid"), "default_walk", boom)


def _bad(tmp_path):
    (tmp_path / "existing_dir.gif").mkdir()
    return [
        (["--speed", "inf"], "--speed"),
        (["--speed", "nan"], "--speed"),
        (["--speed", "1e-300"], "--speed"),
        (["--speed", "1e300"], "--speed"),
        (["--speed", "fast"], "--speed"),
        (["--dpi", "1e6"], "--dpi"),
        (["--dpi", "nan"], "--dpi"),
        (["--dpi", "0.001"], "--dpi"),
        (["--steps", "1000000"], "--steps"),
        (["--steps", "2.5"], "--steps"),
        (["--skip", "1000000000"], "--skip"),
        (["--out", str(tmp_path / "missing" / "walk.gif")], "--out"),
        (["--out", str(tmp_path)], "--out"),
        (["--out", str(tmp_path / "existing_dir.gif")], "--out"),
        (["--out", str(tmp_path / "walk.jpg")], "--out"),
        (["--out", str(tmp_path / "walk")], "--out"),
        (["--steps", "900", "--skip", "1", "--dpi", "600"], "--skip"),  # a huge animation
    ]


@pytest.mark.parametrize("case", range(17))
def test_bad_arguments_one_line_exit_2_before_simulating(case, tmp_path, capsys, no_simulation):
    argv, option = _bad(tmp_path)[case]
    with pytest.raises(SystemExit) as exit_info:
        main(["walk", *argv])
    assert exit_info.value.code == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1, err  # one line, no usage block, no traceback
    assert option in err and "Traceback" not in err
    assert not list(tmp_path.glob("walk*"))


def test_bad_argument_subprocess_no_traceback(tmp_path):
    result = subprocess.run([sys.executable, "-m", "bipedlab", "walk", "--speed", "inf"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert "--speed" in result.stderr and "finite" in result.stderr


@pytest.mark.parametrize("suffix", [".png", ".webp", ".html"])
def test_walk_writes_other_formats(tmp_path, capsys, suffix):
    # --out walk.png crashed after the whole simulation (PillowWriter given fps twice)
    out = tmp_path / f"walk{suffix}"
    assert main(["walk", "--steps", "2", "--out", str(out), "--skip", "100", "--dpi", "30"]) == 0
    assert out.stat().st_size > 0 and f"wrote {out}" in capsys.readouterr().out
    if suffix != ".html":
        with Image.open(out) as im:
            assert getattr(im, "n_frames", 1) > 3


def test_writable_extensions_cover_pillow_and_html():
    from bipedlab.__main__ import writable_extensions

    exts = writable_extensions()
    assert {".gif", ".png", ".apng", ".webp", ".tif", ".tiff", ".html", ".htm"} <= set(exts)
    assert ".jpg" not in exts and ".bmp" not in exts  # single-frame formats would keep one frame only


def test_cold_numba_cache_is_announced(tmp_path, capsys, monkeypatch):
    import bipedlab.__main__ as cli

    monkeypatch.setattr(cli, "simulator_needs_compiling", lambda: True)
    assert main(["walk", "--steps", "1", "--out", "none"]) in (0, 1)
    out = capsys.readouterr().out
    assert out.startswith("compiling the simulator (once per install)")
    monkeypatch.setattr(cli, "simulator_needs_compiling", lambda: False)
    main(["walk", "--steps", "1", "--out", "none"])
    assert "compiling" not in capsys.readouterr().out


def test_cache_check_sees_an_empty_cache(tmp_path):
    # a fresh NUMBA_CACHE_DIR is a cold cache; the package's own cache (warmed by the runs above) is not
    code = "from bipedlab.__main__ import simulator_needs_compiling as f; print(f())"
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    cold = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert cold.stdout.strip() == "True", cold.stderr
    from bipedlab import default_walk
    from bipedlab.__main__ import simulator_needs_compiling

    default_walk(num_steps=1)
    assert simulator_needs_compiling() is False
