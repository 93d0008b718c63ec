"""The registry of actor kinds: what a scene file's `kind = "…"` may name (docs/scenes.md).

A kind is one class, registered with `@register`, that says which keys an actor of the kind takes
(`params`), which keys each of its modes takes (`mode_params`), at which conditions of its own a
mode may end (`until`), and how the actor moves: `enter(mode, now)` switches its local control to
a mode, continuing from its state at `now`, and returns the instant the mode's end condition holds;
`parts(times)` gives what it looks like at each frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..motion.tomlfile import Bounds
from .arm import Motoman, TaskPose, Unreachable, plan_reach
from .luxo import Luxo, plan_hop
from .path import Circle, NoPath, plan_path, potential_field
from .damper import Damper
from .integration import StepTooLarge
from .pendulum import EXTREMES, Pendulum
from .rotation import FASTEST_SPIN, RigidBody, box_inertia, euler_parameters, rotation_matrix
from .shapes import BALL, BOX, POLYLINE, Part

__all__ = ["Param", "Mode", "ActorKind", "ActorProblem", "KINDS", "register", "kind_names",
           "MAX_ACTOR_EVENTS"]


@dataclass(frozen=True)
class Param:
    """A key of an actor or mode table: its range, its default (None: required), its size (None: a
    number, n: a list of n numbers), whether it is in degrees (stored as radians) and its meaning."""

    bounds: Bounds
    default: Any = None
    size: int | None = None
    degrees: bool = False
    doc: str = ""


@dataclass(frozen=True)
class Mode:
    """An activity of the actor's machine bound to a mode of its local control.

    `event` is the machine's event the actor fires when `until` (a condition of the kind, or
    "after" a fixed time) holds; a mode without it lasts until another machine moves it on."""

    activity: str
    event: str | None = None
    until: str | None = None
    after: float | None = None
    values: dict[str, Any] = field(default_factory=dict)


FREE = Mode("")  # an activity no mode table binds: the kind's motion with every mode key at its default

KINDS: dict[str, type["ActorKind"]] = {}


def register(kind: type["ActorKind"]) -> type["ActorKind"]:
    """Class decorator: make `kind` available to scene files as `kind = "<kind.kind>"`."""
    KINDS[kind.kind] = kind
    return kind


def kind_names() -> list[str]:
    return sorted(KINDS)


class ActorKind:
    """The base of every kind. Subclasses set the class variables and implement enter and parts."""

    kind: ClassVar[str]
    summary: ClassVar[str]
    params: ClassVar[dict[str, Param]] = {}
    mode_params: ClassVar[dict[str, Param]] = {}
    until: ClassVar[dict[str, tuple[str, ...]]] = {}  # condition → the mode keys it needs
    step_key: ClassVar[str | None] = None  # the key an integration error points at
    machine_free: ClassVar[bool] = False  # True: the actor needs no machine (it never moves)

    def __init__(self, name: str, values: dict[str, Any], horizon: float):
        self.name = name
        self.values = values
        self.horizon = horizon
        self.modes: dict[str, Mode] = {}  # by activity, set by the scene (for check())

    def mode_value(self, mode: Mode, key: str) -> Any:
        """A mode key's value, or its default for a mode that does not set it."""
        value = mode.values.get(key)
        return self.mode_params[key].default if value is None else value

    def check(self) -> list[tuple[str, str, str]]:
        """Problems between the actor's values, as (key, message, hint); none by default."""
        return []

    def size_problem(self) -> tuple[str, str, str] | None:
        """(key, message, hint) when moving the actor up to its horizon would take more work or
        memory than a kind allows; None by default."""
        return None

    def refuse_oversized(self) -> None:
        """Raise the size problem as an ActorProblem: a --duration longer than the scene's shows
        it only when the actor moves, after the scene file was checked."""
        problem = self.size_problem()
        if problem is not None:
            raise ActorProblem(problem[1], (), problem[0], problem[2])

    def meet(self, others: list["ActorKind"], gait: Any) -> None:
        """Called once all the scene's actors (`others`, self among them) and its gait (or None)
        exist: an actor that depends on others (a path on the obstacles) looks at them here."""

    def carry(self, parts: list[Part], times: np.ndarray) -> list[Part]:
        """The walking figure's parts (a gait's legs and body), moved by this actor (a path
        bends the walk along itself); unchanged by default."""
        return parts

    def enter(self, mode: Mode, now: float) -> float | None:
        """Switch to `mode` at `now`; the instant `mode.until` (one of the kind's conditions) holds:
        math.inf if not before the horizon, None if never (or the mode has no condition)."""
        raise NotImplementedError

    def parts(self, times: np.ndarray) -> list[Part]:
        """What the actor looks like at each instant of `times`."""
        raise NotImplementedError


def _fixed(points, frames: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(points, dtype=float), (frames,) + np.shape(points)).copy()


# ---------------------------------------------------------------- the kinds of chapters 2 and 3

POSITION = Bounds(-100.0, 100.0, "metres")
LENGTH = Bounds(0.0, 100.0, "metres", open_low=True)
GRAVITY = Bounds(0.0, 100.0, "m/s²", open_low=True)
SWING = Bounds(0.0, 90.0, "degrees")
ANGLE = Bounds(-360.0, 360.0, "degrees")
MASS = Bounds(0.0, 1e6, "kg", open_low=True)
STIFFNESS = Bounds(0.0, 1e9, "N/m", open_low=True)
DAMPING = Bounds(0.0, 1e9, "N·s/m")
FORCE = Bounds(-1e9, 1e9, "N")
TORQUE = Bounds(-1e9, 1e9, "N·m")
SPIN = Bounds(-1000.0, 1000.0, "rad/s")
STEP = Bounds(0.0, 1.0, "seconds", open_low=True)
TOLERANCE = Bounds(0.0, 100.0, "metres", open_low=True)
# The work an integrating kind may do, bounded before its arrays are allocated: an hour (the
# longest duration) at the default step fits each.
MAX_DAMPER_SAMPLES = 4_000_000  # x_i of one mode by 3.6 (32 MB, a tenth of a second)
MAX_ROTATION_STEPS = 400_000  # Runge–Kutta steps of one run (about 0.2 ms each, with the check)
MAX_ACTOR_EVENTS = 20_000  # events one actor may fire in a run, each a step of the timed run (~0.5 ms)
MAX_GRID_POINTS = 160_000  # of a path's potential field: 400 × 400 takes 4 s and 360 MB
THINNEST_BOX = 1e-12  # the least principal moment of inertia of a box over the largest


def _significant(value: float, up: bool) -> float:
    """`value` to two significant digits, rounded up or down, so that a hint's value passes."""
    if not (math.isfinite(value) and value > 0):
        return value
    scale = 10 ** (math.floor(math.log10(value)) - 1)
    return (math.ceil if up else math.floor)(value / scale * (1 - 1e-12 if up else 1 + 1e-12)) * scale


def _too_many(samples: float, limit: int, what: str, horizon: float) -> str | None:
    """The words for `samples` steps over the horizon when they are more than `limit`, else None."""
    if samples <= limit:
        return None
    shown = "too many" if not math.isfinite(samples) else f"{samples:.3g}"
    return f"{shown} {what} over the {horizon:g} s animated, more than the {limit:,} allowed"


@register
class PendulumKind(ActorKind):
    """The simple pendulum of chapter 2 (closed form 2.2), drawn as PENDULO draws it."""

    kind = "pendulum"
    summary = "a simple pendulum, θ(t) = k·cos(ω·t + β) (seed 2.2)"
    params = {
        "length": Param(LENGTH, 3.0, doc="l, the string, from the pivot to the bob's surface"),
        "radius": Param(LENGTH, 1.0, doc="R, the bob's radius"),
        "gravity": Param(GRAVITY, 9.81, doc="g"),
        "amplitude": Param(SWING, doc="k, degrees", degrees=True),
        "phase": Param(ANGLE, 0.0, degrees=True, doc="β, degrees: 0 starts at the right extreme"),
        "pivot": Param(POSITION, (0.0, 5.0, 0.0), 3, doc="fi, the string's top"),
    }
    until = {name: () for name in EXTREMES}

    def __init__(self, name: str, values: dict[str, Any], horizon: float):
        super().__init__(name, values, horizon)
        v = values
        self.model = Pendulum(v["length"], v["radius"], v["gravity"], v["amplitude"], v["phase"],
                              tuple(v["pivot"]))

    def check(self) -> list[tuple[str, str, str]]:
        lowest = self.model.pivot[1] - self.model.swing_length - self.model.radius
        if lowest < -1e-9:
            return [("pivot", f"the bob would swing through the floor: its bottom hangs at "
                              f"y = {lowest:.4g} m", "raise the pivot or shorten the string")]
        too_fast = self.size_problem()
        return [too_fast] if too_fast else []

    def size_problem(self) -> tuple[str, str, str] | None:
        """(key, message, hint) when modes ending at an extreme would fire their events more than
        MAX_ACTOR_EVENTS times over the horizon (up to twice a period): a pendulum too short."""
        if not any(mode.until in EXTREMES for mode in self.modes.values()):
            return None
        period = self.model.period
        swings = 2 * self.horizon / period if period > 0 else math.inf
        over = _too_many(swings, MAX_ACTOR_EVENTS, "swings that end a mode", self.horizon)
        if over is None:
            return None
        slowest = 2 * self.horizon / MAX_ACTOR_EVENTS  # the shortest period that fits
        string = self.model.gravity * (slowest / (2 * math.pi)) ** 2 - self.model.radius
        return ("length", f"a period of {period:.3g} s makes {over}",
                f"a length of at least {_significant(string, up=True):g} m, or a shorter duration")

    def enter(self, mode: Mode, now: float) -> float | None:
        # The swing is the same in every mode; a mode only chooses where its end event fires.
        return self.model.next_time(now, mode.until) if mode.until in EXTREMES else None

    def parts(self, times: np.ndarray) -> list[Part]:
        top, end, centre = self.model.points(times)
        px, py, pz = self.model.pivot
        # BASICFRM's A-frame, in proportion: with the seed's l = 3 and R = 1 its legs stand 2 to
        # either side of the swing, 0.2 thick, and the string is 0.05 thick.
        size = self.model.swing_length
        spread, side, bar = 0.8 * py, 2.0 * self.model.radius, 0.05 * size
        n = len(times)
        frame = [Part(f"{self.name}_frame{i}", POLYLINE, "frame", bar,
                      _fixed([[px - spread, 0, pz + z], [px, py, pz + z], [px + spread, 0, pz + z]], n))
                 for i, z in enumerate((-side, side))]
        frame.append(Part(f"{self.name}_bar", POLYLINE, "frame", bar,
                          _fixed([[px, py, pz - side], [px, py, pz + side]], n)))
        return frame + [Part(f"{self.name}_string", POLYLINE, "metal", 0.0125 * size,
                             np.stack([top, end], axis=1)),
                        Part(f"{self.name}_bob", BALL, "glass", self.model.radius, centre[:, None, :])]


class _Segment:
    """A stretch of an integrated motion: samples every `step` seconds from `start`."""

    def __init__(self, start: float, step: float, values: np.ndarray):
        self.start, self.step, self.values = start, step, values

    def at(self, t: np.ndarray) -> np.ndarray:
        """Linear interpolation between samples (the last sample past the end)."""
        u = np.clip((np.asarray(t, dtype=float) - self.start) / self.step, 0, len(self.values) - 1)
        i = np.minimum(np.floor(u).astype(int), len(self.values) - 2) if len(self.values) > 1 else np.zeros_like(u, int)
        if len(self.values) == 1:
            return np.repeat(self.values[:1], np.size(u), axis=0)
        w = (u - i).reshape(np.shape(u) + (1,) * (self.values.ndim - 1))
        return self.values[i] * (1 - w) + self.values[i + 1] * w


class _Segments:
    """The motion of an integrated actor as one segment per mode entered, in time order."""

    def __init__(self) -> None:
        self.items: list[_Segment] = []

    def add(self, segment: _Segment) -> None:
        while self.items and self.items[-1].start >= segment.start - 1e-12:
            self.items.pop()  # a mode left at the instant it was entered
        if self.items:  # the last mode's motion past this one's start is never read: let it go
            last = self.items[-1]
            keep = int(math.ceil((segment.start - last.start) / last.step)) + 2
            if keep < len(last.values):
                last.values = last.values[:keep].copy()
        self.items.append(segment)

    def at(self, times: np.ndarray) -> np.ndarray:
        starts = np.array([s.start for s in self.items])
        which = np.maximum(np.searchsorted(starts, times, side="right") - 1, 0)
        out = None
        for k, segment in enumerate(self.items):
            mask = which == k
            if mask.any():
                values = segment.at(times[mask])
                if out is None:
                    out = np.zeros((len(times),) + values.shape[1:])
                out[mask] = values
        return out


@register
class DamperKind(ActorKind):
    """The damper of section 3.1: a vertical piston on a spring and a dashpot, 3.6 integrated."""

    kind = "damper"
    summary = "a mass–spring–dashpot piston, x by the recurrence 3.6"
    params = {
        "mass": Param(MASS, doc="m"),
        "stiffness": Param(STIFFNESS, doc="k"),
        "damping": Param(DAMPING, 0.0, doc="b"),
        "step": Param(STEP, 0.0, doc="Δt; 0 (the default) picks 1 ms or less"),
        "base": Param(POSITION, (0.0, 0.0, 0.0), 3, doc="the foot of the cylinder"),
        "length": Param(LENGTH, 1.0, doc="the cylinder's height"),
        "stroke": Param(LENGTH, 0.6, doc="how far the rod stands out of the cylinder at x = 0"),
    }
    mode_params = {
        "force": Param(FORCE, 0.0, doc="F_ext, N; positive presses the piston in"),
        "position": Param(POSITION, doc="for until = \"reach\": the x (m) that ends the mode"),
        "tolerance": Param(TOLERANCE, 0.001, doc="for until = \"rest\": |x − F/k| and |x'|/ω_n below it"),
    }
    until = {"reach": ("position",), "rest": ()}
    step_key = "step"

    def __init__(self, name: str, values: dict[str, Any], horizon: float):
        super().__init__(name, values, horizon)
        self.model = Damper(values["mass"], values["stiffness"], values["damping"])
        step = values["step"]
        # (a hair under the largest step, which the check, rounding differently, may find too coarse)
        self.step = step if step > 0 else min(0.001, self.model.largest_step() * (1 - 1e-9))
        self.motion = _Segments()
        self.motion.add(_Segment(0.0, self.step, np.zeros((1, 1))))

    def check(self) -> list[tuple[str, str, str]]:
        too_long = self.size_problem()
        if too_long is not None:
            return [too_long]
        try:
            self.model.check_step(self.step)
        except StepTooLarge as exc:
            return [("step", str(exc), f"use step = {exc.suggested:g} or less (or leave it out)")]
        return []

    def size_problem(self) -> tuple[str, str, str] | None:
        """(key, message, hint) when a mode's x_i over the horizon would be more than
        MAX_DAMPER_SAMPLES: a step given that fine, or a mass so light (a spring so stiff) that
        the step 3.6 can trust is (1 ms or less, ω_n·Δt ≤ 0.0163)."""
        samples = self.horizon / self.step if self.step > 0 else math.inf
        over = _too_many(samples, MAX_DAMPER_SAMPLES, "steps of eq. 3.6", self.horizon)
        if over is None:
            return None
        finest = self.horizon / MAX_DAMPER_SAMPLES  # the finest step that fits
        if self.values["step"] > 0:
            return ("step", f"the step {self.step:g} s makes {over}",
                    f"use step = {_significant(finest, up=True):g} or more, or a shorter duration")
        m, k = self.model.mass, self.model.stiffness
        trusted = Damper(1.0, 1.0, 0.0).largest_step()  # ω_n·Δt of the coarsest step 3.6 can trust
        return ("mass", f"with mass {m:g} kg and stiffness {k:g} N/m the step eq. 3.6 can trust is "
                        f"{self.step:.3g} s, which makes {over}",
                f"a mass of at least {_significant(k * (finest / trusted) ** 2, up=True):g} kg, a "
                f"stiffness of at most {_significant(m * (trusted / finest) ** 2, up=False):g} N/m, "
                "or a shorter duration")

    def state(self, now: float) -> tuple[float, float]:
        """x and x' at `now` (x' from the backward difference over one step, 3.3)."""
        x0, x1 = self.motion.at(np.array([now - self.step, now]))[:, 0]
        return float(x1), float((x1 - x0) / self.step)

    def enter(self, mode: Mode, now: float) -> float | None:
        self.refuse_oversized()
        x, v = self.state(now)
        force = self.mode_value(mode, "force")
        count = max(1, int(math.ceil((self.horizon - now) / self.step)) + 1)
        xs = self.model.integrate(x, v, force, self.step, count)
        self.motion.add(_Segment(now, self.step, xs[:, None]))
        return self._end(mode, now, xs, force)

    def _end(self, mode: Mode, now: float, xs: np.ndarray, force: float) -> float | None:
        if mode.until == "reach":
            target = self.mode_value(mode, "position")
            side = np.sign(xs - target)
            if side[0] == 0:
                return now
            crossed = np.flatnonzero(side[1:] != side[0])
            if not len(crossed):
                return math.inf  # not before the horizon
            i = int(crossed[0])  # between samples i and i + 1
            share = (target - xs[i]) / (xs[i + 1] - xs[i])
            return float(now + (i + share) * self.step)
        if mode.until == "rest":
            tol = self.mode_value(mode, "tolerance")
            speed = np.abs(np.diff(xs, prepend=xs[0])) / self.step / self.model.natural_frequency
            near = (np.abs(xs - force / self.model.stiffness) <= tol) & (speed <= tol)
            # Rest is where the piston stays near its equilibrium from then on.
            away = np.flatnonzero(~near)
            first = 0 if not len(away) else int(away[-1]) + 1
            return float(now + first * self.step) if first < len(xs) else math.inf
        return None

    def parts(self, times: np.ndarray) -> list[Part]:
        x = self.motion.at(np.asarray(times, dtype=float))[:, 0]
        bx, by, bz = self.values["base"]
        length, stroke = self.values["length"], self.values["stroke"]
        n = len(times)
        top = by + length + stroke - x  # the rod's top: x presses it down
        piston = np.maximum(top - stroke, by + 0.02)  # the piston head inside the cylinder
        width = 0.18 * length
        rod = np.stack([np.stack([np.full(n, bx), piston, np.full(n, bz)], -1),
                        np.stack([np.full(n, bx), top, np.full(n, bz)], -1)], axis=1)
        head = np.stack([np.full(n, bx), top, np.full(n, bz)], -1)[:, None, :]
        coils = np.linspace(0.0, 1.0, 97)
        phi = coils * 8 * 2 * math.pi
        spring_y = by + coils[None, :] * (top[:, None] - by - 0.06)
        spring = np.stack([bx + 1.6 * width * np.cos(phi)[None, :].repeat(n, 0), spring_y,
                           bz + 1.6 * width * np.sin(phi)[None, :].repeat(n, 0)], -1)
        cylinder = _fixed([[bx, by, bz], [bx, by + length, bz]], n)
        plate = np.concatenate([head, np.stack([np.full(n, 2.0 * width), np.zeros(n), np.zeros(n)], -1)[:, None],
                                np.tile([0.0, 0.03, 0.0], (n, 1))[:, None],
                                np.tile([0.0, 0.0, 2.0 * width], (n, 1))[:, None]], axis=1)
        return [Part(f"{self.name}_cylinder", POLYLINE, "body", width, cylinder),
                Part(f"{self.name}_spring", POLYLINE, "spring", 0.015, spring),
                Part(f"{self.name}_rod", POLYLINE, "metal", 0.3 * width, rod),
                Part(f"{self.name}_plate", BOX, "metal", 0.0, plate)]


@register
class RotatingBodyKind(ActorKind):
    """The rigid body of section 3.2 about its centre of mass: a box, Euler's equations integrated."""

    kind = "rotating-body"
    summary = "a box turning about its centre of mass, Euler's equations (3.8 with P_c = 0)"
    params = {
        "mass": Param(MASS, 1.0, doc="m"),
        "size": Param(LENGTH, (1.0, 0.6, 0.3), 3, doc="the box's sides along its x, y, z axes"),
        "centre": Param(POSITION, (0.0, 1.5, 0.0), 3, doc="where its centre of mass stays"),
        "angular_velocity": Param(SPIN, (0.0, 0.0, 0.0), 3, doc="ω at t = 0, body axes"),
        "orientation": Param(ANGLE, (0.0, 0.0, 0.0), 3, degrees=True,
                             doc="X–Y–Z Euler angles of the body at t = 0 (4.9)"),
        "step": Param(STEP, 0.01, doc="Δt of the Runge–Kutta steps"),
    }
    mode_params = {"torque": Param(TORQUE, (0.0, 0.0, 0.0), 3, doc="N, body axes, N·m")}
    step_key = "step"

    def __init__(self, name: str, values: dict[str, Any], horizon: float):
        super().__init__(name, values, horizon)
        # Euler's equations with the inertia and the torque divided by one scale, m·(largest
        # side)², are the same equations: integrated so, a box of 1e-300 kg or 1e-300 m neither
        # underflows nor overflows.
        longest = max(values["size"])
        self.model = RigidBody(box_inertia(1.0, [side / longest for side in values["size"]]))
        self.torque_scale = values["mass"] * longest * longest
        self.step = values["step"]
        a, b, c = values["orientation"]
        eps = _quaternion_product(_quaternion_product(euler_parameters([1, 0, 0], a), euler_parameters([0, 1, 0], b)),
                                  euler_parameters([0, 0, 1], c))
        self.motion = _Segments()
        self.motion.add(_Segment(0.0, self.step, np.concatenate([values["angular_velocity"], eps])[None]))
        self.pending: tuple[float, tuple[float, ...]] | None = None  # (start, torque) of the open mode

    def check(self) -> list[tuple[str, str, str]]:
        problems = []
        moments = np.diag(self.model.inertia)
        if moments.min() < THINNEST_BOX * moments.max():  # the root problem: no torque can turn it
            return [("size", f"the box {list(self.values['size'])} m is too thin to turn: its "
                                     f"moments of inertia are {moments.min() / moments.max():.2g} of one "
                                     "another, and Euler's equations divide by them",
                             "make no side a million times shorter than another")]
        over = self.size_problem()
        if over is not None:
            problems.append(over)
        for activity, mode in self.modes.items():
            # ω grows by up to |N|/I_min a second: past FASTEST_SPIN the run blows up at any step.
            with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
                gain = float(np.linalg.norm(self._torque(mode)) / moments.min() * self.horizon)
            if "torque" in mode.values and not gain <= FASTEST_SPIN:
                problems.append(((("modes", activity), "torque"),
                                 f"a torque of {list(mode.values['torque'])} N·m on a box of "
                                 f"{self.values['mass']:g} kg and sides {list(self.values['size'])} m would "
                                 f"spin it faster than {FASTEST_SPIN:g} rad/s within the {self.horizon:g} s "
                                 "animated", "a smaller torque, or a heavier or larger box"))
        return problems  # type: ignore[return-value]

    def size_problem(self) -> tuple[str, str, str] | None:
        """(key, message, hint) when the run over the horizon would take more than
        MAX_ROTATION_STEPS steps."""
        over = _too_many(self.horizon / self.step, MAX_ROTATION_STEPS, "Runge–Kutta steps", self.horizon)
        if over is None:
            return None
        return ("step", f"the step {self.step:g} s makes {over}",
                f"use step = {_significant(self.horizon / MAX_ROTATION_STEPS, up=True):g} or more, or a "
                "shorter duration")

    def _torque(self, mode: Mode) -> np.ndarray:
        """The mode's torque on the scaled box (infinite where it overflows)."""
        torque = np.asarray(self.mode_value(mode, "torque"), dtype=float)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            return np.where(torque == 0, 0.0, torque / self.torque_scale)

    def enter(self, mode: Mode, now: float) -> float | None:
        # Integrated lazily: a mode is integrated up to when the next one begins (or to the
        # horizon when the parts are asked for), so a mode left at once costs nothing.
        self.refuse_oversized()
        self._integrate_until(now)
        self.pending = (now, tuple(self._torque(mode)))
        return None

    def _integrate_until(self, end: float) -> None:
        if self.pending is None:
            return
        start, torque = self.pending
        self.pending = None
        state = self.motion.at(np.array([start]))[0]
        count = int(math.ceil((end - start) / self.step - 1e-9)) + 1
        if end <= start:
            return
        omegas, epss = self.model.integrate(state[:3], state[3:] / np.linalg.norm(state[3:]), torque,
                                            self.step, count)
        self.motion.add(_Segment(start, self.step, np.concatenate([omegas, epss], axis=1)))

    def parts(self, times: np.ndarray) -> list[Part]:
        self._integrate_until(self.horizon)
        state = self.motion.at(np.asarray(times, dtype=float))
        eps = state[:, 3:] / np.linalg.norm(state[:, 3:], axis=1, keepdims=True)
        axes = rotation_matrix(eps) * (0.5 * np.asarray(self.values["size"]))[None, None, :]
        centre = np.broadcast_to(np.asarray(self.values["centre"], float), (len(times), 3))
        box = np.concatenate([centre[:, None, :], np.transpose(axes, (0, 2, 1))], axis=1)
        return [Part(f"{self.name}_box", BOX, "body", 0.0, box)]


def _quaternion_product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """p ⊗ q for Euler parameters with the scalar last: the rotation q, then p (about fixed axes)."""
    pv, ps, qv, qs = p[:3], p[3], q[:3], q[3]
    return np.concatenate([ps * qv + qs * pv + np.cross(pv, qv), [ps * qs - pv @ qv]])


# ---------------------------------------------------------------- the arm and the lamp of chapter 5

class ActorProblem(ValueError):
    """Bad input that shows only when an actor moves (an IK target off the path): the key of the
    actor's table it concerns (`table` a subtable path such as ("modes", "ToPick")) and a hint."""

    def __init__(self, message: str, table: tuple[str, ...], key: str | None, hint: str):
        super().__init__(message)
        self.table, self.key, self.hint = table, key, hint


def _to_world(points: np.ndarray, origin) -> np.ndarray:
    """Chapter 5's axes (z up) to the scene's (y up, z towards the viewer): (x, y, z) → (x, z, −y)."""
    p = np.asarray(points, dtype=float)
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], -1) + np.asarray(origin, dtype=float)


def _to_chain(point, origin) -> np.ndarray:
    x, y, z = np.asarray(point, dtype=float) - np.asarray(origin, dtype=float)
    return np.array([x, -z, y])


class _Timeline:
    """Piecewise motion: (start, function of t) pieces in time order; a later piece replaces what
    an earlier one said from its start on."""

    def __init__(self, first) -> None:
        self.starts: list[float] = [0.0]
        self.pieces: list = [first]

    def add(self, start: float, piece) -> None:
        while len(self.starts) > 1 and self.starts[-1] >= start - 1e-12:
            self.starts.pop(), self.pieces.pop()
        if self.starts[-1] >= start - 1e-12:  # the first piece replaced at t = 0
            self.starts[-1], self.pieces[-1] = start, piece
            return
        self.starts.append(start)
        self.pieces.append(piece)

    def at(self, t: float):
        k = max(int(np.searchsorted(self.starts, t, side="right")) - 1, 0)
        return self.pieces[k](t)


def _held(value):
    value = np.array(value, dtype=float)
    return lambda t: value.copy()


def _ramp(start: float, begin: float, end: float, seconds: float):
    """A value going from `begin` to `end` in `seconds`, eased (the gripper's jaws)."""
    def value(t: float) -> float:
        s = min(max((t - start) / seconds, 0.0), 1.0) if seconds > 0 else 1.0
        return begin + (end - begin) * s * s * (3 - 2 * s)
    return value


def _unreachable_text(err: Exception, what: str) -> str:
    closest = np.degrees(err.closest_q)  # type: ignore[attr-defined]
    return (f"{what} is unreachable: the closest pose found has residual |r| = {err.residual:.3g} "  # type: ignore[attr-defined]
            f"and misses it by {err.position_error:.3g} m, at joint values "  # type: ignore[attr-defined]
            f"{np.array2string(closest, separator=', ', formatter={'float_kind': lambda v: f'{v:.1f}'})}°")


JOINTS = Bounds(-360.0, 360.0, "degrees")
SECONDS = Bounds(0.0, 3600.0, "seconds", open_low=True)
SHARE = Bounds(0.0, 1.0, "0 open … 1 closed")


@register
class MotomanKind(ActorKind):
    """The Yasukawa Motoman L-3 of section 5.3 with a gripper: each mode may move the tool along a
    straight path to a target (IK along the path, 5.4–5.15) and open or close the jaws."""

    kind = "motoman"
    summary = "the Motoman L-3 arm, DH chain 5.16–5.20 and Newton–Raphson IK along a path"
    params = {
        "l1": Param(LENGTH, 0.5, doc="the upper arm"),
        "l2": Param(LENGTH, 0.4, doc="the forearm"),
        "tool": Param(Bounds(0.0, 10.0, "metres"), 0.1, doc="from the wrist to the gripper's tip along z5"),
        "shoulder": Param(POSITION, (0.0, 0.6, 0.0), 3, doc="where the shoulder stands (on a pedestal)"),
        "home": Param(JOINTS, (0.0, -30.0, 100.0, 110.0, 0.0), 5, degrees=True, doc="θ1..θ5 at t = 0"),
        "grip_time": Param(SECONDS, 0.3, doc="seconds the jaws take to open or close"),
        "workpiece": Param(Bounds(0.0, 1.0, "metres"), 0.06, doc="the side of the cube the jaws carry (0: none)"),
    }
    mode_params = {
        "target": Param(POSITION, size=3, doc="where the tool's tip goes (scene axes, metres)"),
        "pitch": Param(ANGLE, math.pi, degrees=True, doc="θ2+θ3+θ4 at the target (180: the tool points down)"),
        "roll": Param(ANGLE, 0.0, degrees=True, doc="θ5 at the target"),
        "duration": Param(SECONDS, 1.5, doc="seconds the move takes"),
        "grip": Param(SHARE, doc="the jaws' closing at the end of the mode: 0 open, 1 closed"),
    }
    until = {"reached": ("target",)}

    def __init__(self, name: str, values: dict[str, Any], horizon: float):
        super().__init__(name, values, horizon)
        self.arm = Motoman(values["l1"], values["l2"], values["tool"])
        self.home = np.asarray(values["home"], dtype=float)
        self.joints = _Timeline(_held(self.home))
        self.grip = _Timeline(lambda t: 0.0)
        self._cache: dict[float, np.ndarray] = {}

    def goal(self, mode: Mode):
        return TaskPose(tuple(_to_chain(mode.values["target"], self.values["shoulder"])),
                        self.mode_value(mode, "pitch"), self.mode_value(mode, "roll"))

    def check(self) -> list[tuple[str, str, str]]:
        problems = []
        if not self.arm.chain.within_limits(self.home):
            problems.append(("home", "the home pose is outside the joint ranges (docs/actors.md)",
                             "keep θ1 within ±170°, θ2 within −130°..60°, θ3 ±150°, θ4 ±120°"))
        for activity, mode in self.modes.items():
            if mode.values.get("target") is None:
                continue
            try:
                self.arm.solve(self.arm.target_pose(self.goal(mode)))
            except Unreachable as err:
                problems.append(((("modes", activity), "target"),
                                 _unreachable_text(err, f"target {list(mode.values['target'])}"),
                                 f"keep the target within l1 + l2 + tool = {self.arm.reach + self.arm.tool:g} m "
                                 "of the shoulder, or change its pitch"))
        return problems  # type: ignore[return-value]

    def enter(self, mode: Mode, now: float) -> float | None:
        q = self.joints.at(now)
        if mode.values.get("target") is not None:
            duration = self.mode_value(mode, "duration")
            try:
                reach = plan_reach(self.arm, q, self.goal(mode), duration)
            except Unreachable as err:
                raise ActorProblem(_unreachable_text(err, f"the path to target {list(mode.values['target'])}"),
                                   ("modes", mode.activity), "target",
                                   "move the target, or add a waypoint mode so that the straight path "
                                   "stays within reach") from None
            self.joints.add(now, lambda t, r=reach, s=now: r.joint_values(t - s))
        else:
            self.joints.add(now, _held(q))
        grip = mode.values.get("grip")
        if grip is not None:
            self.grip.add(now, _ramp(now, float(self.grip.at(now)), grip, self.values["grip_time"]))
        self._cache.clear()
        return now + self.mode_value(mode, "duration") if mode.until == "reached" else None

    def joint_values(self, times: np.ndarray) -> np.ndarray:
        """θ1..θ5 at each instant (IK at the instant itself along a path: the tip is on it)."""
        out = []
        for t in np.asarray(times, dtype=float):
            key = float(t)
            if key not in self._cache:
                self._cache[key] = self.joints.at(key)
            out.append(self._cache[key])
        return np.array(out)

    def parts(self, times: np.ndarray) -> list[Part]:
        times = np.asarray(times, dtype=float)
        frames = np.array([self.arm.frames(q) for q in self.joint_values(times)])  # (n, 7, 4, 4)
        origin = self.values["shoulder"]
        joints = _to_world(frames[:, [2, 3, 4, 6], :3][..., 3], origin)  # shoulder, elbow, wrist, tip
        z5, y5 = _to_world(frames[:, 6, :3, 2], 0), _to_world(frames[:, 6, :3, 1], 0)
        grip = np.array([self.grip.at(float(t)) for t in times])
        piece = self.values["workpiece"]
        half = 0.5 * piece + (1 - grip) * 0.04 + 0.008  # the jaws' half opening
        tip = joints[:, 3]
        jaws = [Part(f"{self.name}_jaw{i}", POLYLINE, "metal", 0.008,
                     np.stack([tip + sign * half[:, None] * y5, tip + sign * half[:, None] * y5
                               + 0.06 * z5], axis=1)) for i, sign in enumerate((-1.0, 1.0))]
        palm = Part(f"{self.name}_palm", POLYLINE, "metal", 0.01,
                    np.stack([tip - half[:, None] * y5, tip + half[:, None] * y5], axis=1))
        ox, oy, oz = origin
        n = len(times)
        pedestal = np.zeros((n, 4, 3))
        pedestal[:, 0] = (ox, oy / 2, oz)
        pedestal[:, 1:] = np.diag([0.07, oy / 2, 0.07])
        parts = [Part(f"{self.name}_pedestal", BOX, "frame", 0.0, pedestal),
                 Part(f"{self.name}_arm", POLYLINE, "body", 0.035, joints[:, :3]),
                 Part(f"{self.name}_wrist", POLYLINE, "metal", 0.02, joints[:, 2:]),
                 palm] + jaws
        if piece > 0:
            parts.append(self._workpiece(times, tip + (0.03 + 0.5 * piece) * z5, grip, piece))
        return parts

    def _workpiece(self, times: np.ndarray, centre: np.ndarray, grip: np.ndarray, side: float) -> Part:
        """The cube between the jaws while they are closed, left where they opened; unseen (of no
        size) before the first grip, which is where it waits."""
        held = grip >= 1 - 1e-9
        box = np.zeros((len(times), 4, 3))
        where, size = centre[int(np.argmax(held))], 0.0  # the first grip's place (frame 0's if none)
        for i in range(len(times)):
            if held[i]:
                where, size = centre[i], 0.5 * side
            box[i, 0], box[i, 1:] = where, np.eye(3) * size
        return Part(f"{self.name}_workpiece", BOX, "glass", 0.0, box)


@register
class ConveyorKind(ActorKind):
    """A belt that brings a workpiece to its end (the pick and place of 5.3 needs one): in a mode
    with a `speed` the belt runs, and the piece rides it until it reaches the end."""

    kind = "conveyor"
    summary = "a belt carrying a cube from its start to its end at a mode's speed"
    params = {
        "start": Param(POSITION, (-1.4, 0.3, 0.0), 3, doc="the belt's top surface where a piece starts"),
        "end": Param(POSITION, (-0.5, 0.3, 0.0), 3, doc="where the piece stops"),
        "width": Param(LENGTH, 0.2, doc="the belt's width"),
        "workpiece": Param(LENGTH, 0.06, doc="the side of the cube it carries"),
    }
    mode_params = {"speed": Param(Bounds(0.0, 100.0, "m/s"), 0.0, doc="the belt's speed (0: stopped)")}
    until = {"arrived": ()}

    def __init__(self, name: str, values: dict[str, Any], horizon: float):
        super().__init__(name, values, horizon)
        self.start, self.end = (np.asarray(values[k], dtype=float) for k in ("start", "end"))
        self.length = float(np.linalg.norm(self.end - self.start))
        self.travel = _Timeline(lambda t: np.array([0.0, 0.0]))  # (the piece along the belt, the belt)

    def check(self) -> list[tuple[str, str, str]]:
        if self.length < 1e-6:
            return [("end", "the belt's end is its start", "put `end` away from `start`")]
        return []

    def enter(self, mode: Mode, now: float) -> float | None:
        piece, belt = self.travel.at(now)
        speed = self.mode_value(mode, "speed")
        if speed > 0 and piece >= self.length - 1e-9:
            piece = 0.0  # the piece at the end was taken: the next one starts
        self.travel.add(now, lambda t, p=piece, b=belt, s=speed, t0=now:
                        np.array([min(p + s * (t - t0), self.length), b + s * (t - t0)]))
        if mode.until != "arrived":
            return None
        return now if piece >= self.length - 1e-9 else (now + (self.length - piece) / speed if speed > 0 else math.inf)

    def parts(self, times: np.ndarray) -> list[Part]:
        travel = np.array([self.travel.at(float(t)) for t in np.asarray(times, dtype=float)])
        n, axis = len(travel), (self.end - self.start) / self.length
        side = np.cross(axis, [0.0, 1.0, 0.0])
        side = side / (np.linalg.norm(side) or 1.0)
        belt = np.zeros((n, 4, 3))
        belt[:, 0] = (self.start + self.end) / 2 - [0, 0.03, 0]
        belt[:, 1:] = [axis * (self.length / 2 + 0.05), [0, 0.03, 0], side * self.values["width"] / 2]
        cleats = []
        for k in range(6):  # marks on the belt, moving with it
            s = (travel[:, 1] + k * self.length / 6) % self.length
            at = self.start + s[:, None] * axis
            cleats.append(Part(f"{self.name}_mark{k}", POLYLINE, "spring", 0.006,
                               np.stack([at - side * self.values["width"] / 2, at + side * self.values["width"] / 2], 1)))
        half = self.values["workpiece"] / 2
        piece = np.zeros((n, 4, 3))
        piece[:, 0] = self.start + travel[:, :1] * axis + [0, half, 0]
        piece[:, 1:] = np.eye(3) * half
        return [Part(f"{self.name}_belt", BOX, "frame", 0.0, belt), *cleats,
                Part(f"{self.name}_workpiece", BOX, "glass", 0.0, piece)]


@register
class LuxoKind(ActorKind):
    """The Luxo lamp of section 5.4 hopping: each mode is a phase of the hop (its `until`: crouched,
    lift-off, touchdown, settled), the hop planned by `esm.actors.luxo.plan_hop`; a crouch starts a
    new hop from where the last one landed."""

    kind = "luxo"
    summary = "the Luxo lamp, chain 5.21–5.24 on a hopping base: crouch, launch, flight, land"
    params = {
        "l1": Param(LENGTH, 0.3, doc="the lower arm"),
        "l2": Param(LENGTH, 0.3, doc="the upper arm"),
        "base": Param(POSITION, (-1.0, 0.0, 0.0), 3, doc="the base plate at t = 0 (on the floor)"),
        "stand": Param(JOINTS, (0.0, -110.0, 90.0, 80.0), 4, degrees=True,
                       doc="θ1..θ4 standing (θ1 the heading: 0 hops along +x)"),
        "distance": Param(Bounds(0.0, 100.0, "metres"), 0.5, doc="how far a hop goes"),
        "height": Param(LENGTH, 0.25, doc="how high the base rises"),
        "crouch_depth": Param(LENGTH, 0.1, doc="how far the head sinks in the crouch"),
        "crouch_time": Param(SECONDS, 0.4, doc="seconds of the crouch"),
        "launch_time": Param(SECONDS, 0.15, doc="seconds of the launch"),
        "land_time": Param(SECONDS, 0.4, doc="seconds of the landing"),
        "gravity": Param(GRAVITY, 9.81, doc="g"),
    }
    until = {name: () for name in ("crouched", "lift-off", "touchdown", "settled")}

    def __init__(self, name: str, values: dict[str, Any], horizon: float):
        super().__init__(name, values, horizon)
        self.lamp = Luxo(values["l1"], values["l2"])
        self.problem: tuple[str, str, str] | None = None
        try:
            self.hop = plan_hop(self.lamp, values["stand"], distance=values["distance"], height=values["height"],
                                crouch_depth=values["crouch_depth"], crouch_time=values["crouch_time"],
                                launch_time=values["launch_time"], land_time=values["land_time"],
                                gravity=values["gravity"])
        except (Unreachable, ValueError) as err:
            self.hop = None
            text = (_unreachable_text(err, f"the crouch {values['crouch_depth']:g} m deep")
                    if isinstance(err, Unreachable) else str(err))
            self.problem = ("crouch_depth" if isinstance(err, Unreachable) else "stand", text,
                            "a shallower crouch, or a standing posture with more bend")
        start = np.concatenate([np.zeros(3), values["stand"]])
        self.pose = _Timeline(_held(start))  # (the base in the lamp's axes, θ1..θ4)
        self.origin = np.zeros(3)  # where the hop under way started

    def check(self) -> list[tuple[str, str, str]]:
        return [self.problem] if self.problem else []

    def enter(self, mode: Mode, now: float) -> float | None:
        if mode.until is None or self.hop is None:
            self.pose.add(now, _held(self.pose.at(now)))
            return None
        phase = list(self.until).index(mode.until)
        ends = [0.0] + [t for t, _ in self.hop.events]
        if phase == 0:
            self.origin = self.pose.at(now)[:3] * [1, 1, 0]
        begin, end = ends[phase], ends[phase + 1]
        self.pose.add(now, lambda t, o=self.origin, s=now - begin, e=end:
                      self.hop.joint_values(min(t - s, e)) + np.concatenate([o, np.zeros(4)]))
        return now + end - begin

    def parts(self, times: np.ndarray) -> list[Part]:
        qs = np.array([self.pose.at(float(t)) for t in np.asarray(times, dtype=float)])
        frames = np.array([self.lamp.frames(q) for q in qs])  # base, {1}..{4}
        origin = self.values["base"]
        joints = _to_world(frames[:, [0, 3, 4]][..., :3, 3], origin)  # the base, elbow, head
        x4 = _to_world(frames[:, 4, :3, 0], 0)
        n = len(times)
        plate = np.zeros((n, 4, 3))
        plate[:, 0] = joints[:, 0] + [0, 0.01, 0]
        plate[:, 1:] = np.diag([0.09, 0.01, 0.09])
        shade = np.stack([joints[:, 2] - 0.02 * x4, joints[:, 2] + 0.12 * x4], axis=1)
        bulb = joints[:, 2] + 0.13 * x4
        return [Part(f"{self.name}_base", BOX, "metal", 0.0, plate),
                Part(f"{self.name}_arm", POLYLINE, "body", 0.015, joints),
                Part(f"{self.name}_shade", POLYLINE, "metal", 0.05, shade),
                Part(f"{self.name}_bulb", BALL, "glass", 0.03, bulb[:, None, :])]


# ---------------------------------------------------------------- the walker among obstacles of chapter 7

@register
class ObstacleKind(ActorKind):
    """A round obstacle standing on the floor, that a `path` plans around; it needs no machine."""

    kind = "obstacle"
    summary = "a cylinder on the floor that paths go around (seed 7.1)"
    machine_free = True
    params = {
        "centre": Param(POSITION, size=2, doc="(x, z) on the floor"),
        "radius": Param(LENGTH, 0.3, doc="the cylinder's radius"),
        "height": Param(LENGTH, 0.5, doc="the cylinder's height"),
        "potential": Param(Bounds(0.0, 1e6, "", open_low=True), 1.0, doc="P_i of 7.1: higher keeps a path further off"),
    }

    def enter(self, mode: Mode, now: float) -> float | None:
        return None

    def circle(self) -> Circle:
        return Circle(tuple(self.values["centre"]), self.values["radius"], self.name, self.values["potential"])

    def parts(self, times: np.ndarray) -> list[Part]:
        (x, z), r, h = self.values["centre"], self.values["radius"], self.values["height"]
        phi = np.linspace(0.0, 2 * math.pi, 49)
        ring = np.stack([x + r * np.cos(phi), np.zeros_like(phi), z + r * np.sin(phi)], -1)
        n = len(times)
        parts = [Part(f"{self.name}_ring{k}", POLYLINE, "frame", 0.01, _fixed(ring + [0, y, 0], n))
                 for k, y in enumerate((0.0, h))]
        # the silhouette of the cylinder in the oblique view, and its front
        for k, a in enumerate((0.5 * math.pi - 0.88, 1.5 * math.pi - 0.88, 0.5 * math.pi + 0.7)):
            foot = [x + r * math.cos(a), 0.0, z + r * math.sin(a)]
            parts.append(Part(f"{self.name}_edge{k}", POLYLINE, "frame", 0.01,
                              _fixed([foot, [foot[0], h, foot[2]]], n)))
        return parts


@register
class PathKind(ActorKind):
    """The walk of a scene's gait led along a path planned around the scene's obstacles (7.1.2 on
    the potential field of 7.1.1): the figure's forward distance is its distance along the path."""

    kind = "path"
    summary = "a path planned around the obstacles (7.1), along which the gait's figure walks"
    params = {
        "start": Param(POSITION, (0.0, 0.0), 2, doc="(x, z) where the walk starts"),
        "goal": Param(POSITION, size=2, doc="(x, z) to reach"),
        "region": Param(POSITION, size=4, doc="(xmin, zmin, xmax, zmax): the floor the path may use"),
        "clearance": Param(Bounds(0.0, 100.0, "metres"), 0.3, doc="how close the path comes to an obstacle"),
        "resolution": Param(LENGTH, 0.1, doc="the potential field's grid"),
        "alpha": Param(Bounds(0.0, 1e6, ""), 1.0, doc="α of 7.2: the weight of the potential"),
        "speed": Param(Bounds(0.0, 100.0, "m/s"), 0.0, doc="the walker's speed; 0: the gait's velocity"),
    }
    until = {"arrived": ()}

    def __init__(self, name: str, values: dict[str, Any], horizon: float):
        super().__init__(name, values, horizon)
        self.problem: tuple[str, str, str] | None = None
        self.corners = np.array([values["start"], values["goal"]], dtype=float)
        self.speed = values["speed"] or 0.5

    def meet(self, others: list[ActorKind], gait: Any) -> None:
        if not self.values["speed"] and gait is not None:
            self.speed = gait.velocity
        obstacles = [a.circle() for a in others if isinstance(a, ObstacleKind)]
        v = self.values
        x0, z0, x1, z1 = v["region"]
        if not (x0 < x1 and z0 < z1):
            self.problem = ("region", "the region must be (xmin, zmin, xmax, zmax) with xmin < xmax and "
                            "zmin < zmax", "e.g. region = [-1, -2, 6, 2]")
            return
        self.problem = self.size_problem()
        if self.problem is not None:
            return
        try:
            field = potential_field(v["region"], obstacles, resolution=v["resolution"])
            path = plan_path(field, v["start"], v["goal"], clearance=v["clearance"], alpha=v["alpha"])
        except NoPath as err:
            box = "" if err.region is None else (" (the start's free region: x %.2f..%.2f, z %.2f..%.2f)"
                                                 % (err.region[0], err.region[2], err.region[1], err.region[3]))
            self.problem = ("goal", f"no path from the start to the goal: {err}{box}",
                            "move an obstacle named above, lower `clearance`, or widen `region`")
            return
        except ValueError as err:
            self.problem = ("start" if "start" in str(err) else "goal", str(err),
                            "keep the start and the goal on the free floor, `clearance` away from obstacles")
            return
        self.corners = path.corners

    def check(self) -> list[tuple[str, str, str]]:
        return [self.problem] if self.problem else []

    def size_problem(self) -> tuple[str, str, str] | None:
        """(key, message, hint) when the potential field's grid would have more than
        MAX_GRID_POINTS points (its direct solution takes memory faster than the points)."""
        x0, z0, x1, z1 = self.values["region"]
        resolution = self.values["resolution"]
        points = ((x1 - x0) / resolution + 1) * ((z1 - z0) / resolution + 1)
        if points <= MAX_GRID_POINTS:
            return None
        coarsest = math.sqrt((x1 - x0) * (z1 - z0) / MAX_GRID_POINTS) * 1.05  # the +1s and rounding
        key = "region" if resolution == self.params["resolution"].default else "resolution"
        return (key, f"the region {x1 - x0:g} × {z1 - z0:g} m at a resolution of {resolution:g} m is a "
                     f"grid of {points:.3g} points, more than the {MAX_GRID_POINTS:,} allowed for the "
                     "potential field (solved directly: about 2.5 KB a point)",
                f"use resolution = {_significant(coarsest, up=True):g} or more, or a smaller region")

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.corners, axis=0), axis=1).sum())

    def enter(self, mode: Mode, now: float) -> float | None:
        # The walk starts at t = 0 at a constant speed: it is at the goal at length / speed.
        return max(now, self.length / self.speed) if mode.until == "arrived" else None

    def along(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The point (x, z) at distance s along the path (straight on past either end) and the
        heading there, turned smoothly through the corners over 0.2 m."""
        s = np.asarray(s, dtype=float)
        gaps = np.linalg.norm(np.diff(self.corners, axis=0), axis=1)
        marks = np.concatenate([[0.0], np.cumsum(gaps)])
        headings = np.unwrap(np.arctan2(*np.diff(self.corners, axis=0).T[::-1]))
        k = np.clip(np.searchsorted(marks, s, side="right") - 1, 0, len(gaps) - 1)
        u = s - marks[k]
        direction = np.stack([np.cos(headings[k]), np.sin(headings[k])], -1)
        point = self.corners[k] + u[..., None] * direction
        blend = 0.1
        knots = np.concatenate([[marks[0] - 1.0], np.repeat(marks[1:-1], 2) + np.tile([-blend, blend], len(marks) - 2),
                                [marks[-1] + 1.0]])
        values = np.repeat(headings, 2)
        return point, np.interp(s, knots, values)

    def carry(self, parts: list[Part], times: np.ndarray) -> list[Part]:
        out = []
        for part in parts:
            p = part.points
            if part.shape == BOX:  # the body: its centre along the path, its edges turned with it
                centre, heading = self.along(p[:, 0, 0])
                turn = _turns(heading)
                moved = np.concatenate([self._place(p[:, :1], centre[:, None], heading[:, None]),
                                        np.einsum("fij,fkj->fki", turn, p[:, 1:])], axis=1)
            else:
                point, heading = self.along(p[..., 0])
                moved = self._place(p, point, heading)
            out.append(Part(part.name, part.shape, part.style, part.radius, moved))
        return out

    @staticmethod
    def _place(p: np.ndarray, point: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """The walk's (s, y, lateral) → the floor's (x, y, z): lateral along the path's normal."""
        normal = np.stack([-np.sin(heading), np.cos(heading)], -1)
        ground = point + p[..., 2:3] * normal
        return np.stack([ground[..., 0], p[..., 1], ground[..., 1]], -1)

    def parts(self, times: np.ndarray) -> list[Part]:
        n = len(times)
        line = np.stack([self.corners[:, 0], np.full(len(self.corners), 0.005), self.corners[:, 1]], -1)
        gx, gz = self.values["goal"]
        return [Part(f"{self.name}_line", POLYLINE, "spring", 0.008, _fixed(line, n)),
                Part(f"{self.name}_flag", POLYLINE, "metal", 0.01, _fixed([[gx, 0, gz], [gx, 0.5, gz]], n)),
                Part(f"{self.name}_goal", BALL, "glass", 0.04, _fixed([[gx, 0.5, gz]], n))]


def _turns(heading: np.ndarray) -> np.ndarray:
    """Rotations about y taking the walk's +x to the heading's direction in the floor (x, z)."""
    c, s = np.cos(heading), np.sin(heading)
    z, o = np.zeros_like(c), np.ones_like(c)
    # columns: where the walk's x, y and z axes go
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -1)
