"""Command line: ``python -m bipedlab walk [--steps N] [--out walk.gif] [--skip K]``.

Simulates the course's default gait (:func:`bipedlab.default_walk`: the virtual-constraint PD controller
from the course initial state), prints the gait metrics as a table and why the run stopped, and writes
the animation as a GIF. Needs no display: the animation draws on its own Agg canvas.
"""
from __future__ import annotations

import argparse
import os
import sys
import time


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bipedlab",
        description="bipedlab: a three-link planar biped from kinematics to walking controllers. "
        "The notebooks in notebooks/ tell the story; this command runs the default walk.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    walk = sub.add_parser(
        "walk",
        help="simulate the default controller, print its gait metrics, write an animated GIF",
        description="Simulate the course's default gait (virtual-constraint PD controller, report eq. 13, "
        "from q0 = [pi/9, -pi/9, 0], dq0 = [0, 0, 8]), print the gait metrics (report eq. 14) and write "
        "the animation as a GIF.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    walk.add_argument("--steps", type=_positive_int, default=10, help="number of steps to simulate")
    walk.add_argument("--out", default="walk.gif", help="GIF file to write ('' or 'none': no animation)")
    walk.add_argument("--skip", type=_positive_int, default=20,
                      help="draw every K-th 1 ms sample (20 -> 50 frames per second in real time)")
    walk.add_argument("--speed", type=_positive_float, default=1.0,
                      help="playback speed (the real-time factor; 1 = real time)")
    walk.add_argument("--dpi", type=_positive_float, default=70, help="resolution of the GIF")
    walk.add_argument("--camera", choices=("follow", "fixed"), default="follow",
                      help="follow the hip or show the whole walk")
    return parser


def _walk(args) -> int:
    from .analysis import analyse
    from .simulate import default_walk

    start = time.perf_counter()
    solution = default_walk(num_steps=args.steps)
    elapsed = time.perf_counter() - start
    metrics = analyse(solution)
    print(f"Default walk: {args.steps} steps requested, simulated in {elapsed:.2f} s")
    print(metrics.table())
    print(f"{'status':<26} {solution.status.value:>12}")
    print(f"stopped because: {solution.message}")
    if args.out and args.out.lower() != "none":
        from .viz import animate

        anim = animate(solution, skip=args.skip, speed=args.speed, dpi=args.dpi, camera=args.camera)
        start = time.perf_counter()
        anim.save(args.out)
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
        return _walk(args)
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
