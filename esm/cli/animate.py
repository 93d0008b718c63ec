"""`esm animate SPEC --gait GAIT -o walk.gif|walk.mp4`: the verified machine drives the legs;
`esm animate SPEC --scene SCENE -o OUT.gif|OUT.mp4`: it drives a scene's actors (docs/scenes.md).

Exit codes: 0 the walk was written and every frame satisfies the spec's state properties; 1 it was
written but a frame violates a property (reported on stderr); 2 bad input; 130 interrupted.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any, Callable

from ..base.errors import InputError
from .exits import EXIT_INTERRUPTED, EXIT_OK, EXIT_VIOLATION

DEFAULT_FPS = 30.0
DEFAULT_SIZE = (640, 480)


def register(sub) -> None:
    p = sub.add_parser("animate", help="animate a gait driven by the spec's product machine",
                       description="Run the product of a system under a gait's timing (Girard's "
                                   "equations), move each leg by inverse kinematics and render a "
                                   "side view as a GIF or MP4. Every frame is checked against the "
                                   "spec's state properties.")
    p.add_argument("spec", metavar="SPEC", help="the .esm spec (or a .dve model, imported as `esm import` does)")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--gait", metavar="GAIT", help="the gait file (TOML), e.g. gaits/biped.toml")
    what.add_argument("--scene", metavar="SCENE",
                      help="a scene file (TOML) of actors, e.g. scenes/pendulum-clock.toml")
    p.add_argument("--renderer", choices=("stick", "povray"), default="stick",
                   help="stick: the matplotlib stick figure (default); povray: shaded frames "
                        "ray-traced by POV-Ray (Debian's package povray)")
    p.add_argument("--pov-dir", metavar="DIR",
                   help="with --renderer povray: keep the seed's files there (scene.pov, and a .inc "
                        "data file and a PNG per frame)")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="the animation to write: a .gif or .mp4 file")
    p.add_argument("--system", metavar="NAME", help="the system to run (default: the file's last system)")
    p.add_argument("--duration", type=_positive_float, metavar="S",
                   help="seconds to animate (default: 3 periods, or the scene's duration; with --trace "
                        "and a gait, one period past its last step)")
    p.add_argument("--fps", type=_positive_float, default=DEFAULT_FPS, metavar="N",
                   help=f"frames per second (default {DEFAULT_FPS:g})")
    p.add_argument("--size", type=_size, default=DEFAULT_SIZE, metavar="WxH",
                   help="frame size in pixels (default 640x480)")
    p.add_argument("--trace", metavar="TRACE.json",
                   help="animate this trace (e.g. from `esm check --trace-out`) instead of a timed run")
    p.add_argument("--trace-out", metavar="RUN.json",
                   help="write the timed run as a trace that `esm check`/`--trace` can replay")
    p.add_argument("--footfall", metavar="PNG", help="also write the footfall diagram as a PNG")
    p.add_argument("--strip", action="store_true", help="show the footfall diagram under the animation")
    p.add_argument("--fall", choices=("scripted", "dynamics"), default="scripted",
                   help="how a walk's figure falls once a property fails: tipped over as a whole "
                        "(scripted, the default) or by the tree dynamics of seed 6.1 (docs/scenes.md)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress or summary on stderr")
    p.set_defaults(func=run)


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError("must be a positive number")
    return value


def _size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 640x480, got {text!r}") from None
    if not (64 <= width <= 4096 and 64 <= height <= 4096):
        raise argparse.ArgumentTypeError("width and height must be between 64 and 4096 pixels")
    return width, height


def run(args: argparse.Namespace) -> int:
    from ..api import load
    from ..base.files import atomic_output, check_outputs
    from ..check.trace import load_trace
    from ..drawing.render import FrameRenderer, output_kind, write_footfall
    from ..actors.stage import walk_stage
    from ..motion.gaitfile import load_gait
    from ..motion.walk import frame_count, plan_walk

    kind = output_kind(args.output)
    check_outputs([("-o", args.output), ("--trace-out", args.trace_out), ("--footfall", args.footfall)],
                  [("the spec", args.spec), ("--gait", args.gait), ("--scene", args.scene),
                   ("--trace", args.trace)])
    if args.pov_dir is not None and args.renderer != "povray":
        raise InputError("--pov-dir keeps POV-Ray's files: give it with --renderer povray")
    if args.renderer == "povray" and args.strip:
        raise InputError("--strip draws the footfall diagram under the stick figure; with "
                         "--renderer povray write it apart with --footfall PNG")
    if args.fall == "dynamics" and (args.scene is not None or args.renderer == "povray"):
        raise InputError("--fall dynamics replaces the stick figure's scripted fall in a walk (--gait); "
                         "drop --scene and --renderer povray")
    if args.scene is not None and (args.footfall or args.strip):
        raise InputError("--footfall and --strip draw a gait's legs; a scene (--scene) has none")
    if args.renderer == "povray":
        from ..drawing.povray import find_povray

        find_povray()  # before any work: a missing POV-Ray is known at once
    if args.duration is not None:  # refuse no frame or a billion before reading anything
        frame_count(args.duration, args.fps)
    width, height = args.size
    if kind == "mp4" and (width % 2 or height % 2):
        raise InputError(f"--size {width}x{height}: MP4 (yuv420p) needs an even width and height; "
                         f"try --size {width + width % 2}x{height + height % 2}")
    spec = load(args.spec)
    if not args.quiet:
        for w in spec.warnings:
            print(w.render(spec.source), file=sys.stderr)
    system = spec.system(args.system)
    trace = load_trace(args.trace, system, spec.systems) if args.trace else None
    if args.scene is not None:
        from .animate_scene import run_scene

        return run_scene(args, system, trace, (width, height))
    gait = load_gait(args.gait)
    walk = plan_walk(system, gait, args.duration, args.fps, trace)
    if not args.quiet:
        for line in walk.bounds:
            print(f"esm: timed spec (tick {system.timeunit:g} s): {line}", file=sys.stderr)
        for warning in walk.warnings:
            print(f"esm: warning: {warning}", file=sys.stderr)
    if args.trace_out:
        with atomic_output(args.trace_out) as out:
            out.write(walk.trace.to_json() + "\n")
    scene = walk.scene
    if args.fall == "dynamics":
        from ..actors.fall import fall_by_dynamics

        scene = fall_by_dynamics(scene, gait.velocity)
    if args.footfall:
        write_footfall(args.footfall, scene)
    count = scene.frames
    if args.renderer == "povray":
        from .animate_scene import write_povray

        written = write_povray(args, walk_stage(walk), (width, height))
    else:
        written = write_frames(args, FrameRenderer(scene, (width, height), args.strip).render, count)
    if not written:
        return EXIT_INTERRUPTED
    for v in walk.violations:
        print(f"esm: {v.describe()}", file=sys.stderr)
    if not args.quiet:
        print(f"esm: wrote {args.output}: {count} frames at {args.fps:g} fps "
              f"({count / args.fps:.2f} s); largest IK residual {walk.motion.max_residual:.2e} m",
              file=sys.stderr)
    return EXIT_VIOLATION if walk.violations else EXIT_OK


def write_frames(args: argparse.Namespace, render: Callable[[int], Any], count: int) -> bool:
    """Encode frames 0..count-1 into `args.output` with a progress bar; False (and a message) if
    interrupted, in which case nothing was written."""
    from ..base.progress import Progress
    from ..drawing.render import write_animation

    done = [0]
    progress = Progress(lambda: _bar(done[0], count), enabled=not args.quiet)

    def on_frame(i: int) -> None:
        done[0] = i + 1
        progress.tick()

    try:
        write_animation(args.output, render, count, args.fps, on_frame)
    except KeyboardInterrupt:
        progress.done()
        print(f"esm: interrupted after {done[0]} of {count} frames; {args.output} was not written",
              file=sys.stderr)
        return False
    progress.done()
    return True


def _bar(done: int, total: int, width: int = 30) -> str:
    filled = int(width * done / total) if total else width
    return f"animate [{'#' * filled}{'.' * (width - filled)}] frame {done}/{total}"
