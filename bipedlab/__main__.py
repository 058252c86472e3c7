"""Command line: ``python -m bipedlab walk [--steps N] [--out walk.gif] [--skip K]``, and for lecturers
``python -m bipedlab grade SUB.ipynb ... --out grades.csv`` (:mod:`bipedlab.course.grading`) and
``python -m bipedlab release --student DIR`` (:mod:`bipedlab.course.release`).

Simulates the course's default gait (:func:`bipedlab.default_walk`: the virtual-constraint PD controller
from the course initial state), prints the gait metrics as a table and why the run stopped, and writes
the animation (GIF by default; see :func:`writable_extensions` for the other formats). Needs no display:
the animation draws on its own Agg canvas.

Every argument is checked before the simulation starts: a bad one gives a one-line error and exit code 2,
never a traceback after a long run.
"""
from __future__ import annotations

import argparse
import glob
import math
import os
import sys
import time

MAX_STEPS = 1000
"""Largest ``--steps``: up to 2 s of 1 ms samples per step is at most 2 million samples (a few hundred MB)."""
SPEED_RANGE = (1e-3, 1e3)  # playback speed: 1000x slow motion to 1000x fast forward
DPI_RANGE = (10.0, 600.0)  # below 10 the walker is a few pixels; 600 is print quality
MAX_SKIP = 10_000  # one frame every 10 s of simulated time
MAX_ANIMATION_PIXELS = 4e9
"""Bound on frames x pixels per frame of the animation (each frame is kept as one byte per pixel)."""
_FIGURE_INCHES = (6.0, 4.0)  # about the size of the follow-camera figure of :func:`bipedlab.animate`
_MAX_STEP_SECONDS = 2.0  # a step lasts at most 2 s (then the walker stood still)

TIME_LIMIT_RANGE = (1.0, 86400.0)  # [s] per submitted notebook: a second to a day
MEMORY_GIB_RANGE = (0.25, 1024.0)  # [GiB] below 256 MiB Python and numpy do not start
COMPILING_MESSAGE = "compiling the simulator (once per install)…"


def writable_extensions() -> dict[str, str]:
    """File suffixes the walk animation can be written to, each with the matplotlib writer used.

    ``.gif`` (pillow, one palette for all frames), every format pillow saves as a multi-frame image
    (``.png``/``.apng`` animated PNG, ``.webp``, ``.tif``/``.tiff``, ``.pdf`` one page per frame, ...),
    ``.html``/``.htm`` (matplotlib's HTMLWriter: a page plus a folder of frames), and the video formats of
    ffmpeg when ffmpeg is installed. Single-frame formats (``.jpg``, ``.bmp``) are refused: they would
    keep one frame of the walk.
    """
    from matplotlib import animation
    from PIL import Image

    Image.init()
    found = {ext: "pillow" for ext, fmt in Image.registered_extensions().items() if fmt in Image.SAVE_ALL}
    if animation.writers.is_available("html"):
        found.update({".html": "html", ".htm": "html"})
    if animation.writers.is_available("ffmpeg"):
        found.update({ext: "ffmpeg" for ext in (".mp4", ".m4v", ".mov", ".mkv", ".avi", ".webm")})
    found[".gif"] = "gif"  # bipedlab's own pillow path (BipedAnimation.save)
    return dict(sorted(found.items()))


def simulator_needs_compiling() -> bool:
    """True when numba has no valid cached machine code for the compiled engine yet (a cold cache).

    Reads numba's cache index of the engine's entry point, :func:`bipedlab.simulation.compiled_engine.run_into`,
    whose cached machine code includes everything it calls (the index is empty when the file is missing or
    its source changed). If numba's internals differ, falls back to looking for the engine's index files.
    """
    try:
        from bipedlab.simulation import compiled_engine as engine
    except Exception:  # noqa: BLE001 - no compiled engine: nothing to compile
        return False
    try:
        return not engine.run_into._cache._cache_file._load_index()
    except Exception:  # noqa: BLE001
        cache_dir = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(os.path.dirname(engine.__file__), "__pycache__")
        return not glob.glob(os.path.join(cache_dir, "**", "compiled.*.nbi"), recursive=True)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage block): ``prog: error: message (see --help)``."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _int_in(low: int, high: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
        if value > high:
            raise argparse.ArgumentTypeError(f"expected a positive integer of at most {high}, got {value}")
        return value

    return parse


def _float_in(low: float, high: float):
    def parse(text: str) -> float:
        value = _number(text, "a positive number")
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected a number in [{low:g}, {high:g}], got {text!r}")
        return value

    return parse


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="python -m bipedlab",
        description="bipedlab: a three-link planar biped from kinematics to walking controllers. "
        "The notebooks in notebooks/ tell the story; this command runs the default walk.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    walk = sub.add_parser(
        "walk",
        help="simulate the default controller, print its gait metrics, write an animated GIF",
        description="Simulate the course's default gait (virtual-constraint PD controller, report eq. 13, "
        "from q0 = [pi/9, -pi/9, 0], dq0 = [0, 0, 8]), print the gait metrics (report eq. 14) and write "
        "the animation as a GIF (or another format chosen by the suffix of --out).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    walk.add_argument("--steps", type=_int_in(1, MAX_STEPS), default=10,
                      help=f"number of steps to simulate (at most {MAX_STEPS})")
    walk.add_argument("--out", default="walk.gif",
                      help="animation file to write: .gif, .png (animated), .webp, .tiff, .pdf, .html "
                      "(.mp4 etc. with ffmpeg); '' or 'none': no animation")
    walk.add_argument("--skip", type=_int_in(1, MAX_SKIP), default=20,
                      help="draw every K-th 1 ms sample (20 -> 50 frames per second in real time)")
    walk.add_argument("--speed", type=_float_in(*SPEED_RANGE), default=1.0,
                      help=f"playback speed (the real-time factor; 1 = real time), in [{SPEED_RANGE[0]:g}, "
                      f"{SPEED_RANGE[1]:g}]")
    walk.add_argument("--dpi", type=_float_in(*DPI_RANGE), default=70,
                      help=f"resolution of the animation, in [{DPI_RANGE[0]:g}, {DPI_RANGE[1]:g}]")
    walk.add_argument("--camera", choices=("follow", "fixed"), default="follow",
                      help="follow the hip or show the whole walk")
    from bipedlab.course.grading import DEFAULT_MEMORY_BYTES, DEFAULT_TIME_LIMIT

    grade = sub.add_parser(
        "grade",
        help="execute submitted notebooks, judge their check() answers, write grades.csv",
        description="Execute each submitted notebook in its own kernel (a temporary copy of its folder, a time "
        "limit, a memory cap), collect the answer of every check(key, answer) it calls, judge the answers again "
        "in a fresh process from the installed package and write one CSV row per submission (docs/lecturers.md).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    grade.add_argument("submissions", nargs="+", help="the submitted .ipynb files")
    grade.add_argument("--out", default="grades.csv", help="CSV file to write, one row per submission")
    grade.add_argument("--json", default=None,
                       help="also write Gradescope's results.json (with several submissions the path needs "
                       "{name}, the notebook's name without .ipynb)")
    grade.add_argument("--exercises", default=None,
                       help="the exercises graded, comma-separated keys or notebook numbers (e.g. 01,02.gravity_vector); "
                       "default: every exercise some submission's code names")
    grade.add_argument("--time-limit", type=_float_in(*TIME_LIMIT_RANGE), default=DEFAULT_TIME_LIMIT,
                       help="wall-clock limit per notebook [s]")
    grade.add_argument("--memory", type=_float_in(*MEMORY_GIB_RANGE), default=DEFAULT_MEMORY_BYTES / 2**30,
                       help="address-space cap of each submission's kernel and judge [GiB]")
    grade.add_argument("--workers", type=int, default=None,
                       help="submissions graded at a time (default: the usable cores)")
    release = sub.add_parser(
        "release",
        help="write the student release of the notebooks (answer cells as stubs, no outputs)",
        description="Write every notebook with its outputs stripped and each exercise answer cell (marked with "
        "a pencil) turned into its stub (answer = ...), for students.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    release.add_argument("--student", required=True, metavar="DIR", help="folder to write the notebooks to")
    release.add_argument("--notebooks", default=None, metavar="SRC",
                         help="folder of the source notebooks (default: the repository's notebooks/)")
    return parser


def _grade(args) -> int:
    from bipedlab.course.grading import expected_exercises, grade, write_csv, write_gradescope

    expected = expected_exercises(args.exercises) if args.exercises else None
    missing = [s for s in args.submissions if not os.path.isfile(s)]
    if missing:
        raise ValueError(f"not a file: {', '.join(missing)}")
    if args.json and len(args.submissions) > 1 and "{name}" not in args.json:
        raise ValueError(f"--json: {len(args.submissions)} submissions need a path with {{name}} in it")

    def progress(result):
        problems = f"  [{'; '.join(result.problems)}]" if result.problems else ""
        print(f"{result.file}: {result.score:g} / {result.max_score:g} in {result.seconds:.1f} s{problems}", flush=True)

    grades = grade(args.submissions, expected, time_limit=args.time_limit,
                   memory_bytes=int(args.memory * 2**30), workers=args.workers, progress=progress)
    write_csv(grades, args.out)
    print(f"wrote {args.out}: {len(grades)} submissions")
    if args.json:
        for path in write_gradescope(grades, args.json):
            print(f"wrote {path}")
    return 0


def _release(args) -> int:
    from bipedlab.course.release import release

    for notebook in release(args.student, args.notebooks):
        print(f"wrote {notebook.path} ({notebook.answer_cells} answer cells as stubs)")
    return 0


def _wants_animation(out: str) -> bool:
    return bool(out) and out.lower() != "none"


def _check_out(out: str) -> str | None:
    """Why ``--out`` cannot be written (checked before simulating), or None."""
    path = os.path.abspath(out)
    suffix = os.path.splitext(out)[1].lower()
    if os.path.isdir(path):
        return f"{out!r} is a directory; give a file name such as {os.path.join(out, 'walk.gif')!r}"
    folder = os.path.dirname(path)
    if not os.path.isdir(folder):
        return f"the folder {os.path.dirname(out) or folder!r} of {out!r} does not exist"
    if not os.access(folder, os.W_OK):
        return f"the folder {os.path.dirname(out) or folder!r} is not writable"
    if os.path.exists(path) and not os.access(path, os.W_OK):
        return f"{out!r} exists and is not writable"
    extensions = writable_extensions()
    if suffix not in extensions:
        got = f"the suffix {suffix!r}" if suffix else "no suffix"
        return f"{out!r} has {got}; the animation can be written as {', '.join(extensions)} (or 'none')"
    return None


def _check_walk(args, parser) -> None:
    """Exit 2 with a one-line message for arguments that only fail together, before any simulation."""
    if _wants_animation(args.out):
        problem = _check_out(args.out)
        if problem:
            parser.error(f"argument --out: {problem}")
        # worst case: every step lasts 2 s; each frame is kept as one byte per pixel until written
        frames = math.ceil(args.steps * _MAX_STEP_SECONDS * 1000 / args.skip)
        pixels = frames * _FIGURE_INCHES[0] * _FIGURE_INCHES[1] * args.dpi**2
        if pixels > MAX_ANIMATION_PIXELS:
            parser.error(
                f"argument --skip: {args.steps} steps drawn every {args.skip} ms at {args.dpi:g} dpi could need "
                f"{pixels / 1e9:.3g} GB of frames (limit {MAX_ANIMATION_PIXELS / 1e9:g} GB); raise --skip, "
                "lower --dpi or --steps, or use --out none"
            )


def _walk(args) -> int:
    from bipedlab.analysis.metrics import analyse
    from bipedlab.simulation.hybrid import default_walk

    if simulator_needs_compiling():
        print(COMPILING_MESSAGE, flush=True)
    start = time.perf_counter()
    solution = default_walk(num_steps=args.steps)
    elapsed = time.perf_counter() - start
    metrics = analyse(solution)
    print(f"Default walk: {args.steps} steps requested, simulated in {elapsed:.2f} s")
    print(metrics.table())
    print(f"{'status':<26} {solution.status.value:>12}")
    print(f"stopped because: {solution.message}")
    if _wants_animation(args.out):
        from bipedlab.viz import animate

        writer = writable_extensions()[os.path.splitext(args.out)[1].lower()]
        anim = animate(solution, skip=args.skip, speed=args.speed, dpi=args.dpi, camera=args.camera)
        start = time.perf_counter()
        anim.save(args.out, writer=None if writer == "gif" else writer)
        elapsed = time.perf_counter() - start
        size_kb = os.path.getsize(args.out) / 1024
        print(
            f"wrote {args.out}: {anim.num_frames} frames at {anim.fps:.3g} fps, {size_kb:.0f} kB, "
            f"real-time factor {anim.real_time_factor:.3g} (simulated {anim.simulated_time:.3f} s in "
            f"{anim.animation_time:.3f} s of animation; rendered in {elapsed:.2f} s)"
        )
    return 0 if not solution.fell else 1


def main(argv=None) -> int:
    """Entry point of ``python -m bipedlab`` (and the ``bipedlab`` console script); returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "walk":
        walk_parser = parser._subparsers._group_actions[0].choices["walk"]
        _check_walk(args, walk_parser)
        try:
            return _walk(args)
        except KeyboardInterrupt:
            print(f"{walk_parser.prog}: interrupted", file=sys.stderr)
            return 130
        except (OSError, ValueError) as exc:  # e.g. the disk filled up while writing: one line, no traceback
            print(f"{walk_parser.prog}: error: {exc}", file=sys.stderr)
            return 2
    if args.command in ("grade", "release"):
        command_parser = parser._subparsers._group_actions[0].choices[args.command]
        try:
            return (_grade if args.command == "grade" else _release)(args)
        except KeyboardInterrupt:
            print(f"{command_parser.prog}: interrupted", file=sys.stderr)
            return 130
        except (OSError, ValueError) as exc:
            print(f"{command_parser.prog}: error: {exc}", file=sys.stderr)
            return 2
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
