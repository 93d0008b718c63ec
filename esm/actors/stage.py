"""A play: a verified system and a scene put together. The product decides what happens next (the
timed run, or a given trace), each actor's local control how it moves meanwhile; every frame's
state is checked against the spec's properties, and the result is plain data to draw.

    >>> import esm
    >>> from esm.actors.scenefile import load_scene
    >>> from esm.actors.stage import plan_scene
    >>> play = plan_scene(esm.load("specs/pendulum-clock.esm").system(),
    ...                   load_scene("scenes/pendulum-clock.toml"), 4.0, 10)
    >>> len(play.stage.times), play.violations
    (40, [])
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..check.product import Product, State
from ..check.trace import Trace
from ..lang.model import System
from ..motion.timed import EPS, LegEvent, TimedRun, run_timers, schedule_timers
from ..base.errors import InputError
from ..motion.walk import FrameViolation, Walk, captions, check_frames, frame_times, plan_walk
from .integration import StepTooLarge
from .kinds import FREE, MAX_ACTOR_EVENTS, ActorKind, ActorProblem, Mode
from .scenefile import ActorSpec, Scene, bind_scene
from .shapes import BOX, POLYLINE, Part

__all__ = ["ActorTimer", "Stage", "Play", "plan_scene", "walk_stage"]


class ActorTimer:
    """An actor as the timed run sees it (an `EventTimer`): its machine's activity picks the mode
    of its local control, and a mode's end condition makes the mode's event fall due."""

    def __init__(self, spec: ActorSpec, actor: ActorKind):
        self.machine = spec.machine
        self.spec, self.actor = spec, actor
        self.activity = ""
        self.events = 0  # timed events fired, bounded by MAX_ACTOR_EVENTS
        self.due: float | None = None
        self._again: float | None = None  # a self-loop fired: re-enter the mode at this instant

    def timed_events(self) -> dict[str, str]:
        return {m.event: m.event for m in self.spec.modes.values() if m.event is not None}

    def timed_kind(self, event: str, source: str, dest: str) -> str | None:
        # Only the action leaving the mode's activity ends the mode; the event elsewhere (a sync
        # self-loop, say) takes no time, as a leg's lift event does outside its support.
        return event if self.mode(source).event == event else None

    def mode(self, activity: str) -> Mode:
        return self.spec.modes.get(activity, FREE)

    def _enter(self, activity: str, now: float) -> None:
        self.activity = activity
        mode = self.mode(activity)
        try:
            due = self.actor.enter(mode, now)
        except (StepTooLarge, ActorProblem) as exc:
            exc.actor = self.actor  # type: ignore[attr-defined]  (for the message's position)
            raise
        if mode.until == "after":
            due = now + (mode.after or 0.0)
        self.due = due if mode.event is not None else None

    def _settle(self) -> None:
        if self._again is not None:
            now, self._again = self._again, None
            self._enter(self.activity, now)

    def start(self, activity: str) -> None:
        self._enter(activity, 0.0)

    def is_due(self, event: str, activity: str, now: float) -> bool:
        self._settle()
        return (activity == self.activity and self.mode(activity).event == event
                and self.due is not None and self.due <= now + EPS)

    def fired(self, event: str, now: float) -> None:
        # The mode is over; if the machine stays in the activity (a self-loop) it starts again.
        self.due = None
        self._again = now
        self.events += 1
        if self.events >= MAX_ACTOR_EVENTS:  # whatever the kind: time moves on only by such events
            exc = ActorProblem(f"it fired its modes' events {MAX_ACTOR_EVENTS:,} times by t = {now:.4g} s, "
                               "more than a run may take", ("modes", self.activity)
                               if self.activity in self.spec.modes else (), "event",
                               "make its modes last longer, or animate a shorter --duration")
            exc.actor = self.actor  # type: ignore[attr-defined]
            raise exc

    def entered(self, activity: str, now: float) -> None:
        self._again = None
        self._enter(activity, now)

    def starts_timing(self, activity: str) -> bool:
        return self.mode(activity).event is not None

    def next_due(self, now: float) -> float | None:
        self._settle()
        return self.due if self.due is not None and self.due > now + EPS else None


@dataclass
class Stage:
    """What to draw, frame by frame: every actor's parts, the caption, and the frames whose state
    violates a property (drawn red, with `violation_text`)."""

    times: np.ndarray
    parts: list[Part]
    captions: list[str]
    violated: np.ndarray
    violation_text: str = ""
    title: str = ""
    # Per frame, the x the camera follows (a walk's body), or None for a fixed camera.
    camera_x: np.ndarray | None = None

    @property
    def frames(self) -> int:
        return len(self.times)


@dataclass
class Play:
    """Everything `esm animate --scene` draws and reports."""

    system: System
    scene: Scene
    trace: Trace
    events: list[LegEvent]
    stage: Stage
    states: list[State]
    violations: list[FrameViolation]
    warnings: list[str] = field(default_factory=list)


def plan_scene(system: System, scene: Scene, duration: float | None, fps: float,
               trace: Trace | None = None, progress: Callable[[], None] | None = None) -> Play:
    """Bind `scene` to `system`, run it for `duration` seconds (None: the scene's duration) or
    time the given `trace`, move every actor, check each frame and build the stage."""
    bind_scene(scene, system)
    origin = "--duration" if duration is not None else "the scene's duration"
    duration = duration if duration is not None else scene.duration
    times = frame_times(duration, fps, origin)
    actors = [spec.make(duration) for spec in scene.actors]
    for actor in actors:
        actor.meet(actors, scene.gait)
    timers = [ActorTimer(spec, actor) for spec, actor in zip(scene.actors, actors) if spec.machine]
    warnings: list[str] = []
    if scene.gait is not None:
        return _plan_with_legs(system, scene, duration, fps, trace, actors, timers)
    try:
        if trace is None:
            run_trace, events, stalled = run_timers(system, timers, duration, progress=progress)
            if stalled is not None and not any(True for _ in Product(system).steps(run_trace.states[-1])):
                # Otherwise the product only has zero-time steps left, and the actors go on in
                # their last modes: a finished controller, not a stuck one.
                warnings.append(f"the product deadlocks at t = {stalled:.3f} s; the actors go on in "
                                "their last modes")
        else:
            run_trace, events, late = schedule_timers(trace, timers)
            warnings.extend(late)
    except (StepTooLarge, ActorProblem) as exc:
        raise _step_error(scene, exc) from None
    run = TimedRun(run_trace, (), events, duration)
    states = [run_trace.states[k] for k in run.state_indices(times)]
    violated, violations = check_frames(system, states, times)
    text = f"{violations[0].property} fails at t = {violations[0].time:.2f} s" if violations else ""
    stage = Stage(times, _parts(scene, actors, times), captions(system, run, states, times), violated,
                  text, scene.name)
    return Play(system, scene, run_trace, events, stage, states, violations, warnings)


def _parts(scene: Scene, actors: list[ActorKind], times: np.ndarray) -> list[Part]:
    parts: list[Part] = []
    for actor in actors:
        try:
            parts.extend(actor.parts(times))
        except (StepTooLarge, ActorProblem) as exc:  # a lazily integrated mode
            exc.actor = actor  # type: ignore[attr-defined]
            raise _step_error(scene, exc) from None
    return parts


def _plan_with_legs(system: System, scene: Scene, duration: float, fps: float, trace: Trace | None,
                    actors: list[ActorKind], timers: list[ActorTimer]) -> Play:
    """A scene that holds legs: the walk of its gait, with the actors as further timers of the
    same run, drawn together (the camera follows the walking body when there are no actors)."""
    if trace is not None:
        raise InputError(f"{scene.filename}: --trace with a scene that holds legs (`gait`) is not "
                         "supported; animate the trace with --gait, or drop `gait` from the scene")
    try:
        walk = plan_walk(system, scene.gait, duration, fps, others=timers)  # type: ignore[arg-type]
    except (StepTooLarge, ActorProblem) as exc:
        raise _step_error(scene, exc) from None
    legs = walk_stage(walk)
    for actor in actors:
        legs.parts = actor.carry(legs.parts, legs.times)
    legs.parts.extend(_parts(scene, actors, legs.times))
    legs.title = scene.name
    if actors:  # actors stand still in the world: a fixed camera that sees the whole walk
        legs.camera_x = None
    return Play(system, scene, walk.trace, walk.run.events, legs, walk.states, walk.violations,
                walk.warnings)


def _step_error(scene: Scene, exc: StepTooLarge | ActorProblem):
    """The integration error as a diagnostic at the step key of the actor that raised it (an
    actor's other problem at the key it names)."""
    actor = getattr(exc, "actor", None)
    if isinstance(exc, ActorProblem):
        where = ("actors", actor.name, *exc.table) if actor is not None else ()
        return scene.error(f"actor `{actor.name if actor else '?'}`: {exc}", where, exc.key, exc.hint)
    if actor is not None and actor.step_key:
        return scene.error(f"actor `{actor.name}`: {exc}", ("actors", actor.name), actor.step_key,
                           f"use {actor.step_key} = {exc.suggested:g} or less")
    return scene.error(str(exc), (), None, f"use a step of {exc.suggested:g} s or less")


def walk_stage(walk: Walk) -> Stage:
    """A walk's figure as parts for the shaded renderer: each leg's joints as a polyline (in 3-D,
    so the far legs stand behind), the body as a box, the camera following the body. The figure
    does not tip over after a violation; its frames are red."""
    gait, motion = walk.gait, walk.motion
    n = len(motion.times)
    segments = [np.linalg.norm(np.diff(j[0], axis=0), axis=1) for j in motion.joints]
    radius = 0.06 * min(float(s[s > 1e-9].min()) for s in segments)  # legs thin beside their segments
    parts = [Part(f"leg_{i}", POLYLINE, "metal", radius, joints) for i, joints in enumerate(motion.joints)]
    hips = np.array([leg.hip for leg in gait.legs])
    lo, hi = hips[:, 0].min(), hips[:, 0].max()
    side = float(np.abs(hips[:, 2]).max()) + 0.04
    if hi - lo < gait.body_length / 4:  # legs from one point: an upright torso (as the stick figure)
        centre, half = [(lo + hi) / 2, gait.body_height + gait.body_length / 2, 0.0], [0.06, gait.body_length / 2, side]
    else:
        centre, half = [(lo + hi) / 2, gait.body_height + 0.02, 0.0], [max(gait.body_length, hi - lo) / 2, 0.04, side]
    body = np.zeros((n, 4, 3))
    body[:, 0] = centre
    body[:, 0, 0] += motion.body_x
    body[:, 1:] = np.diag(half)
    parts.append(Part("body", BOX, "body", 0.0, body))
    scene = walk.scene
    return Stage(motion.times, parts, list(scene.captions), scene.violated, scene.violation_text,
                 gait.name, camera_x=motion.body_x + centre[0])
