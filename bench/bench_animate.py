"""Benchmark: a 10-second biped walk at 30 fps, 640×480, rendered end to end (timed run, IK,
drawing, encoding) to MP4, then to GIF. Prints milliseconds per frame for each stage.

    .venv/bin/python bench/bench_animate.py [--duration 10] [--fps 30] [--size 640x480]

Target (issue 3): under 10 ms per frame for MP4 on a 2-core machine.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--spec", default=str(ROOT / "specs/biped.esm"))
    parser.add_argument("--gait", default=str(ROOT / "gaits/biped.toml"))
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.split("x"))

    start = time.perf_counter()
    import matplotlib  # noqa: F401  (its import is a one-off cost, reported on its own)

    import esm
    from esm.drawing.render import FrameRenderer, write_animation
    from esm.motion.gaitfile import load_gait
    from esm.motion.walk import plan_walk
    imported = time.perf_counter()
    system, gait = esm.load(args.spec).system(), load_gait(args.gait)
    loaded = time.perf_counter()

    stages: dict[str, float] = {}
    walk = plan_walk(system, gait, args.duration, args.fps, stages=stages)
    frames = walk.scene.frames
    renderer = FrameRenderer(walk.scene, (width, height))
    setup = time.perf_counter()
    for i in range(frames):
        renderer.render(i)
    draw = time.perf_counter() - setup

    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for suffix in ("mp4", "gif"):
            out = Path(tmp) / f"walk.{suffix}"
            renderer = FrameRenderer(walk.scene, (width, height))
            t0 = time.perf_counter()
            write_animation(out, renderer.render, frames, args.fps)
            results[suffix] = (time.perf_counter() - t0, out.stat().st_size)

    per = 1000.0 / frames
    planned = sum(stages.values())
    print(f"{frames} frames, {width}x{height}, {args.fps:g} fps, {walk.motion.max_residual:.1e} m "
          f"largest IK residual")
    print(f"  one-off: imports {1000 * (imported - start):.0f} ms, spec+gait {1000 * (loaded - imported):.0f} ms")
    for name, seconds in stages.items():
        print(f"  {name:<16} {seconds * per:7.3f} ms/frame")
    print(f"  {'draw (blit)':<16} {draw * per:7.3f} ms/frame")
    for suffix, (seconds, size) in results.items():
        encode = seconds - draw
        total = planned + seconds
        print(f"  {suffix.upper():<4} draw+encode {seconds * per:7.3f} ms/frame (encode ≈ {encode * per:.3f}); "
              f"end to end {total * per:.3f} ms/frame; {size / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
