"""A walk: a verified system and a gait put together — the timed run, the motion of every leg, the
state at every frame checked against the spec's properties, and the scene to draw.

This is the API under `esm animate`:

    >>> import esm
    >>> from esm.motion.gaitfile import load_gait
    >>> from esm.motion.walk import plan_walk
    >>> walk = plan_walk(esm.load("specs/biped.esm").system(), load_gait("gaits/biped.toml"), 2.0, 10)
    >>> len(walk.scene.times), walk.violations
    (20, [])
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ..base.errors import InputError
from ..check.product import State, Step
from ..check.trace import Trace
from ..check.verdicts import failing_invariants
from ..lang.model import System
from .gaitfile import Gait, bind_gait
from .legs import Motion, describe_unreachable, plan_motion
from .scene import Bar, Scene
from .timed import (LIFT, TOUCHDOWN, EventTimer, LegClock, LegEvent, TimedRun, Timing, bounds_report,
                    due_instants, schedule_trace, timed_run, timing_warnings, warning_tolerance)

__all__ = ["FrameViolation", "Walk", "leg_clocks", "timing_of", "plan_walk", "together_warnings", "frame_times",
           "frame_count", "MAX_FRAMES", "DEPTH", "project", "check_frames", "captions"]

# The side view is seen slightly from above and from the left: a point z metres towards the viewer
# is drawn 0.3·z to the left and 0.25·z lower, so legs on the two sides of the body do not overlap.
DEPTH = (-0.3, -0.25)
MAX_FRAMES = 100_000  # an hour at 30 fps is 108,000: more is a mistake, and memory and hours to draw
CAPTION_WIDTH = 58  # characters per caption line, so the activities of six legs fit at 640 px


def project(points: np.ndarray) -> np.ndarray:
    """World points (..., 3) to the picture's plane (..., 2)."""
    points = np.asarray(points, dtype=float)
    return np.stack([points[..., 0] + DEPTH[0] * points[..., 2],
                     points[..., 1] + DEPTH[1] * points[..., 2]], axis=-1)


@dataclass(frozen=True)
class FrameViolation:
    """The first frame at which property `property` does not hold."""

    frame: int
    time: float
    property: str
    text: str
    state: str

    def describe(self) -> str:
        return (f"frame {self.frame} (t = {self.time:.3f} s) violates property `{self.property}`: "
                f"{self.text}\n    state: {self.state}")


@dataclass
class Walk:
    """Everything `esm animate` draws and reports."""

    system: System
    gait: Gait
    run: TimedRun
    motion: Motion
    scene: Scene
    states: list[State]
    violations: list[FrameViolation]
    warnings: list[str]
    bounds: list[str] = field(default_factory=list)  # a timed spec: the `within` bounds the run used

    @property
    def trace(self) -> Trace:
        return self.run.trace


def leg_clocks(gait: Gait) -> list[LegClock]:
    """What the timed run needs of each leg of `gait` (a leg is a LegClock with a body)."""
    return list(gait.legs)


def timing_of(gait: Gait) -> Timing:
    """Girard's period and support time of `gait`."""
    return Timing(gait.period, gait.support_time)


SHORTER = "give a shorter --duration or a lower --fps"  # what `esm animate` can do about too many frames


def frame_count(duration: float, fps: float, origin: str = "--duration", remedy: str = SHORTER) -> int:
    """round(duration × fps), refused with an InputError unless it is between 1 and MAX_FRAMES.
    `origin` says where the duration came from, `remedy` what to do about too many frames."""
    frames = duration * fps
    if not math.isfinite(frames) or round(frames) > MAX_FRAMES:
        raise InputError(f"the animation would have {frames:.3g} frames ({origin}: {duration:.4g} s "
                         f"at {fps:g} fps); at most {MAX_FRAMES}: {remedy}")
    if round(frames) < 1:
        raise InputError(f"{origin}: {duration:.4g} s at {fps:g} fps gives no frame: give a --duration "
                         f"of at least one frame ({1 / fps:.4g} s) or a higher --fps")
    return int(round(frames))


def frame_times(duration: float, fps: float, origin: str = "--duration", remedy: str = SHORTER
                ) -> np.ndarray:
    """The instant of each frame: round(duration × fps) frames, the first at 0 (see frame_count)."""
    return np.arange(frame_count(duration, fps, origin, remedy)) / fps


def plan_walk(system: System, gait: Gait, duration: float | None, fps: float,
              trace: Trace | None = None, progress: Callable[[], None] | None = None,
              stages: dict[str, float] | None = None, others: Sequence[EventTimer] = (),
              too_long: tuple[str, str] | None = None) -> Walk:
    """Bind `gait` to `system`, run it (or time the given `trace`), move the legs, check each frame.

    `duration` None means three periods for a run, or one period past the last step of a trace.
    In a timed run, a foot target out of reach before any property fails is a SpecError naming the
    leg and the time (after a failure the figure falls and its feet no longer matter). A given
    trace need not respect the gait (a counterexample may hold a leg down too long), so there it is
    only a warning and the leg stretches as far as it can. `others` time further events in the run
    (a scene's actors, esm.actors.stage). `stages`, if given, receives the seconds
    each stage took (for the benchmark). `too_long`: where a trace's duration comes from and what
    to do when it has too many frames, for a caller without --duration and --fps."""
    clock = _StageClock(stages)
    bind_gait(gait, system)
    clocks, timing = leg_clocks(gait), timing_of(gait)
    if trace is None:
        origin = ("--duration" if duration is not None else
                  "three periods of the gait, the default --duration")
        duration = duration if duration is not None else 3 * gait.period
        frame_count(duration, fps, origin)  # before the run, which takes as long as the walk
        run = timed_run(system, clocks, timing, duration, progress=progress, others=others)
    else:
        origin = ("--duration" if duration is not None else
                  "the trace's last step and a period, the default --duration")
        run = schedule_trace(trace, clocks, timing, duration)
    clock.lap("timed run")
    remedy = SHORTER
    if too_long is not None and trace is not None:
        origin, remedy = too_long
    times = frame_times(run.duration, fps, origin, remedy)
    states = [run.trace.states[k] for k in run.state_indices(times)]
    violated, violations = check_frames(system, states, times)
    freeze = float(times[violations[0].frame]) if violations else None
    clock.lap("frames checked")
    motion = plan_motion(gait, [run.phases(i) for i in range(len(gait.legs))], times, freeze,
                         stop_unreachable=trace is None)
    clock.lap("motion and IK")
    failure = motion.unreachable
    warnings = together_warnings(gait, run) + timing_warnings(run, timing)
    if failure is not None and (freeze is None or failure.time < freeze):
        if trace is not None:
            warnings.append(describe_unreachable(failure) + "; the leg stretches as far as it can")
        else:
            raise gait.leg_error(gait.leg(failure.leg), describe_unreachable(failure), "chain",
                                 "lower body.height, shorten the stride, lengthen the segments, "
                                 "or check that the controller lets the leg lift in time")
    if run.stalled_at is not None:
        warnings.append(f"the timed run stops at t = {run.stalled_at:.3f} s: no lift or touchdown "
                        "can happen any more")
    bounds: list[str] = []
    if system.timed:  # section 16: which bounds the run used, and the gait's times against them
        bounds, off = bounds_report(run, timing, gait.tolerance)
        warnings += off
    scene = _scene(system, gait, run, motion, states, violated, violations)
    clock.lap("scene")
    return Walk(system, gait, run, motion, scene, states, violations, warnings, bounds)


def together_warnings(gait: Gait, run: TimedRun) -> list[str]:
    """A warning per kind of step of `run` (a handshake, a sync event, a broadcast) that lifted or
    landed several legs together and so made one of them wait for another to fall due
    (docs/animation.md, rule 1): the first such step, and how many there were."""
    tolerance = warning_tolerance(run.trace.system)
    by_step: dict[int, list[tuple[LegEvent, float]]] = {}
    for event, due in zip(run.events, due_instants(run, timing_of(gait))):
        if due is not None:
            by_step.setdefault(event.step, []).append((event, due))
    found: dict[tuple[str, frozenset[int]], list] = {}
    for index, moved in by_step.items():
        last = max(due for _, due in moved)
        late = [(event, last - due) for event, due in moved if due < last - tolerance]
        if late and moved[0][0].time <= last + tolerance:  # the step waited for the last leg
            how = _how(run.trace.steps[index][0])
            found.setdefault((how, frozenset(e.leg for e, _ in moved)), []).append((moved, late))
    return [_together(gait, how, steps) for (how, _), steps in found.items()]


def _how(step: Step) -> str:
    """The kind of step and its label, as the spec writes it."""
    if step.kind in ("handshake", "broadcast"):
        send = next((a for a in step.actions if a.op == "send"), step.actions[0])
        return f"{step.kind} `{send.op_text}`"
    return f"{step.kind} event `{step.event}`"


def _together(gait: Gait, how: str, steps: list) -> str:
    """The warning for the steps `how` that moved the same legs together, from the first of them."""
    moved, late = steps[0]
    verb = {LIFT: ("lifts", "lift"), TOUCHDOWN: ("lands", "land")}

    def legs(kind: str) -> str:
        named = [f"{gait.legs[e.leg].machine} (phase {gait.legs[e.leg].phase:g})"
                 for e, _ in moved if e.kind == kind]
        if len(named) == 1:
            return f"leg {named[0]} {verb[kind][0]}"
        return f"legs {', '.join(named)} {verb[kind][1]}" if named else ""
    what = " and ".join(part for part in (legs(TOUCHDOWN), legs(LIFT)) if part)
    waits = ", ".join(f"{gait.legs[e.leg].machine} {verb[e.kind][0]} {wait:.3g} s late" for e, wait in late)
    more = f"; {len(steps)} such steps" if len(steps) > 1 else ""
    return (f"{what} together by {how}: the step waits until each is due, so {waits} "
            f"(first at t = {moved[0][0].time:.3g} s{more})")


class _StageClock:
    """Adds the time since the last lap to `stages[name]` (does nothing without `stages`)."""

    def __init__(self, stages: dict[str, float] | None):
        import time

        self._now = time.perf_counter
        self.stages = stages
        self.last = self._now()

    def lap(self, name: str) -> None:
        now = self._now()
        if self.stages is not None:
            self.stages[name] = self.stages.get(name, 0.0) + now - self.last
        self.last = now


def check_frames(system: System, states: Sequence[State], times: np.ndarray):
    """Evaluate every invariant at every frame: a per-frame flag and the first frame of each failure."""
    failing = failing_invariants(system)
    texts = {p.name: p.text for p in system.properties}
    violated = np.zeros(len(states), dtype=bool)
    first: dict[str, FrameViolation] = {}
    cache: dict[State, list[str]] = {}
    for f, state in enumerate(states):
        if state not in cache:
            cache[state] = failing(state)
        if cache[state]:
            violated[f] = True
            for name in cache[state]:
                if name not in first:
                    first[name] = FrameViolation(f, float(times[f]), name, texts[name],
                                                 _show_state(system, state))
    return violated, sorted(first.values(), key=lambda v: v.frame)


def _show_state(system: System, state: State) -> str:
    return ", ".join(f"{m.name}@{system.activity_of(state, m.name)}" for m in system.machines)


def captions(system: System, run: TimedRun, states: Sequence[State], times: np.ndarray) -> list[str]:
    indices = run.state_indices(times)
    last: list[str] = ["—"]
    for step, _ in run.trace.steps:
        last.append(step.event if step.event is not None else last[-1])
    machines = [m.name for m in system.machines]
    out = []
    for k, state in zip(indices, states):
        lines = [""]
        for m in machines:
            item = f"{m}:{system.activity_of(state, m)}"
            if lines[-1] and len(lines[-1]) + 2 + len(item) > CAPTION_WIDTH:
                lines.append("")
            lines[-1] = f"{lines[-1]}  {item}" if lines[-1] else item
        out.append("\n".join([f"last event: {last[k]}"] + lines))
    return out


def _body_outline(gait: Gait, body_x: np.ndarray) -> np.ndarray:
    """A closed outline per frame: an upright torso above the hips when all legs hang from one
    point along the body (a biped), else a horizontal box joining the hips."""
    hips_x = [leg.hip[0] for leg in gait.legs]
    lo, hi = min(hips_x), max(hips_x)
    h, length = gait.body_height, gait.body_length
    if hi - lo < length / 4:
        centre = (lo + hi) / 2
        xs = np.array([-0.06, 0.06, 0.06, -0.06, -0.06]) + centre
        ys = np.array([0.0, 0.0, length, length, 0.0]) + h
    else:
        centre, half = (lo + hi) / 2, max(length, hi - lo) / 2
        xs = np.array([-half, half, half, -half, -half]) + centre
        ys = np.array([-0.02, -0.02, 0.06, 0.06, -0.02]) + h
    outline = np.stack([xs, ys], axis=-1)
    return outline[None] + np.stack([body_x, np.zeros_like(body_x)], axis=-1)[:, None, :]


def _scene(system: System, gait: Gait, run: TimedRun, motion: Motion, states: Sequence[State],
           violated: np.ndarray, violations: list[FrameViolation]) -> Scene:
    times = motion.times
    bars = []
    for i in range(len(gait.legs)):
        for phase in run.phases(i):
            end = run.duration if phase.end is None else min(phase.end, run.duration)
            if end > phase.start:
                bars.append(Bar(i, phase.start, end, not phase.airborne))
    prints = []
    for leg_prints in motion.footprints:
        for p in leg_prints:
            x, y = project(np.array([p.x, 0.0, p.z]))
            prints.append((float(x), float(y), p.down))
    half_width = max((abs(p.z) for leg_prints in motion.footprints for p in leg_prints), default=0.0)
    text = ""
    if violations:
        v = violations[0]
        text = f"{v.property} fails at t = {v.time:.2f} s"
    return Scene(times=times, body=_body_outline(gait, motion.body_x),
                 legs=[project(j) for j in motion.joints], airborne=motion.airborne,
                 far=[leg.hip[2] + leg.foot[1] < 0 for leg in gait.legs],
                 leg_names=[leg.name for leg in gait.legs], footprints=prints,
                 captions=captions(system, run, states, times), violated=violated,
                 violation_text=text, bars=bars, duration=run.duration, depth=DEPTH,
                 ground_half_width=half_width)
