"""The local control of each leg: foot trajectories from a run's support and transfer phases, the
body's motion, and joint angles per frame by inverse kinematics.

World frame: x forward (the walking direction), y up (ground at y = 0), z sideways. The body frame
is the world frame moved to (body_x(t), body height, 0); the body does not pitch or roll.

Foot rules (docs/animation.md): a foot in support stays where it touched down. Its touchdown point
is half a stride ahead of its mid-support point (the hip's position plus the leg's `foot` offset)
at the instant of touchdown, so that a foot in support for the support time sweeps from half a stride
ahead of that point to half a stride behind it: the touchdown point is one stride ahead of the
lift-off point relative to the body. In transfer the foot follows a cycloid-like arc from lift-off to
touchdown, `step_height` high, whose horizontal and vertical speeds are zero at lift-off and at
touchdown. A transfer that never ends (the run stops with the leg in the air) rises to the top of
its arc and stays there.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .gaitfile import Gait, LegSpec
from .kinematics import Chain, joint_positions, solve_ik
from .timed import Phase

__all__ = ["Footprint", "Motion", "Unreachable", "arc", "foot_track", "plan_motion", "describe_unreachable"]


@dataclass(frozen=True)
class Footprint:
    """Where a foot stood on the ground (x, z) from `down` until `up` (None: until the end)."""

    x: float
    z: float
    down: float
    up: float | None


@dataclass(frozen=True)
class Unreachable:
    """The first frame at which a leg's foot target could not be reached."""

    leg: str
    time: float
    distance: float
    reach: float


@dataclass
class Motion:
    """Everything that moves, sampled at `times`; legs in the gait's order.

    `feet` (legs, frames, 3) and `airborne` (legs, frames) give each foot target; `joints[i]`
    (frames, n+1, 3) the world position of each joint of leg i (hip first, foot last) and `angles[i]`
    (frames, n) its joint values; `max_residual` is the largest IK residual over the run (metres)."""

    times: np.ndarray
    body_x: np.ndarray
    feet: np.ndarray
    airborne: np.ndarray
    joints: list[np.ndarray]
    angles: list[np.ndarray]
    footprints: list[list[Footprint]]
    max_residual: float
    unreachable: Unreachable | None


def arc(s: np.ndarray, height: float) -> tuple[np.ndarray, np.ndarray]:
    """The transfer arc at progress s ∈ [0, 1]: (fraction of the horizontal distance, height).

    The horizontal part is a cycloid, s − sin(2πs)/2π, and the vertical part h·sin²(πs): both have
    zero derivative at s = 0 and s = 1, so the foot leaves and lands with zero speed."""
    s = np.asarray(s, dtype=float)
    return s - np.sin(2 * np.pi * s) / (2 * np.pi), height * np.sin(np.pi * s) ** 2


def foot_track(leg: LegSpec, phases: Sequence[Phase], times: np.ndarray, gait: Gait,
               hip_x: Callable[[float], float]) -> tuple[np.ndarray, np.ndarray, list[Footprint]]:
    """The foot target of `leg` at each of `times` (frames, 3), whether it is in the air, and its
    footprints, for the given phases of the leg's machine. `hip_x(t)` is the hip's world x."""
    half = gait.stride / 2
    z = leg.hip[2] + leg.foot[1]
    mid = leg.foot[0]
    feet = np.zeros((len(times), 3))
    feet[:, 2] = z
    airborne = np.zeros(len(times), dtype=bool)
    prints: list[Footprint] = []
    if not phases:
        return feet, airborne, prints
    # The first lift is due at R·P; place the first footprint so that the foot is then half a
    # stride behind its mid-support point (but no further ahead than a touchdown would put it).
    ready = leg.phase * gait.period
    ahead = min(half, gait.velocity * ready - half)
    lift_x = hip_x(0.0) + mid - half  # where a leg that starts in the air took off
    for phase in phases:
        start, end = phase.start, phase.end
        mask = (times >= start - 1e-12) & ((times < end - 1e-12) if end is not None else True)
        if not phase.airborne:
            x = hip_x(0.0) + mid + ahead if not prints and start == 0.0 else hip_x(start) + mid + half
            prints.append(Footprint(x, z, start, end))
            feet[mask, 0] = x
            lift_x = x
            continue
        nominal = gait.transfer_time
        if end is not None:
            land_x, span = hip_x(end) + mid + half, max(end - start, 1e-9)
            progress = (times[mask] - start) / span
        else:
            land_x, span = hip_x(start + nominal) + mid + half, nominal
            progress = np.minimum((times[mask] - start) / span, 0.5)
        along, height = arc(np.clip(progress, 0.0, 1.0), gait.step_height)
        feet[mask, 0] = lift_x + (land_x - lift_x) * along
        feet[mask, 1] = height
        airborne[mask] = True
    return feet, airborne, prints


def plan_motion(gait: Gait, phases: Sequence[Sequence[Phase]], times: np.ndarray,
                freeze_after: float | None = None, stop_unreachable: bool = False) -> Motion:
    """Body and leg motion at `times` for the legs' phases (one list per leg, in gait order).

    With `freeze_after`, time stops for the motion at that instant (the figure falls as a whole
    after a violation; the renderer rotates it). With `stop_unreachable`, a leg's IK stops at its
    first unreachable target before `freeze_after` and holds that pose (the caller refuses the
    walk; solving thousands of unreachable frames would only make it wait)."""
    times = np.asarray(times, dtype=float)
    t = times if freeze_after is None else np.minimum(times, freeze_after)
    body_x = gait.velocity * t
    feet, airborne, prints = [], [], []
    for leg, leg_phases in zip(gait.legs, phases):
        hip0 = leg.hip[0]
        f, a, p = foot_track(leg, leg_phases, t, gait, lambda s, h=hip0: gait.velocity * s + h)
        feet.append(f)
        airborne.append(a)
        prints.append(p)
    feet_arr = np.array(feet)
    body = np.stack([body_x, np.full_like(body_x, gait.body_height), np.zeros_like(body_x)], axis=-1)
    joints: list[np.ndarray] = [np.empty(0)] * len(gait.legs)
    angles: list[np.ndarray] = [np.empty(0)] * len(gait.legs)
    worst, unreachable = 0.0, None
    for group in _groups(gait.legs):
        local_chain = Chain(gait.legs[group[0]].links)
        stop = freeze_after if freeze_after is not None else np.inf
        frames_q, residual, failure = _follow(gait, group, local_chain, feet_arr, body, t,
                                              stop if stop_unreachable else -np.inf)
        worst = max(worst, residual)
        if failure is not None and (unreachable is None or failure.time < unreachable.time):
            unreachable = failure
        for k, i in enumerate(group):
            rot, hip = _leg_frame(gait.legs[i])
            local = joint_positions(local_chain, frames_q[:, k])
            joints[i] = local @ rot.T + hip + body[:, None, :]
            angles[i] = frames_q[:, k]
    return Motion(times, body_x, feet_arr, np.array(airborne), joints, angles, prints, worst, unreachable)


def _groups(legs: Sequence[LegSpec]) -> list[list[int]]:
    """Legs with the same segments, to be solved together in one batched IK call per frame."""
    groups: dict[tuple, list[int]] = {}
    for i, leg in enumerate(legs):
        groups.setdefault(leg.links, []).append(i)
    return list(groups.values())


def _leg_frame(leg: LegSpec) -> tuple[np.ndarray, np.ndarray]:
    base = leg.chain().base
    return base[:3, :3], base[:3, 3]


def _follow(gait: Gait, group: list[int], chain: Chain, feet: np.ndarray, body: np.ndarray,
            times: np.ndarray, stop_before: float = -np.inf) -> tuple[np.ndarray, float, Unreachable | None]:
    """Solve the IK of the legs in `group` frame by frame, each frame warm-started from the last;
    an unreachable target before `stop_before` ends the solving (later frames hold the pose)."""
    rots, hips = zip(*(_leg_frame(gait.legs[i]) for i in group))
    rot = np.array(rots)  # (legs, 3, 3)
    hip = np.array(hips)  # (legs, 3)
    # Targets in each leg's frame 0: R_baseᵀ (foot − body − hip).
    rel = feet[group] - body[None] - hip[:, None, :]  # (legs, frames, 3)
    targets = np.einsum("lji,lfj->lfi", rot, rel)
    q = np.array([gait.legs[i].rest for i in group])
    out = np.empty((len(times), len(group), chain.dof))
    worst, failure = 0.0, None
    previous = q
    for f in range(len(times)):
        # Start from the previous frame's solution moved on by the last frame's change: on a
        # smooth trajectory that is within a Newton step or two of the answer.
        guess = q + (q - previous) if f >= 2 else q
        result = solve_ik(chain, targets[:, f], guess)
        previous, q = q, result.q
        out[f] = q
        worst = max(worst, result.max_residual)
        if failure is None and not np.all(result.converged):
            k = int(np.argmin(result.converged))
            failure = Unreachable(gait.legs[group[k]].name, float(times[f]),
                                  float(np.linalg.norm(targets[k, f])), chain.reach)
            if times[f] < stop_before:
                out[f + 1:] = q
                break
    return out, worst, failure


def describe_unreachable(u: Unreachable) -> str:
    """A sentence for an error message."""
    return (f"leg `{u.leg}`: the foot target at t = {u.time:.3f} s is out of reach "
            f"({u.distance:.3f} m from the hip; the leg reaches {u.reach:.3f} m)"
            if u.distance > u.reach else
            f"leg `{u.leg}`: inverse kinematics did not reach the foot target at t = {u.time:.3f} s "
            f"({u.distance:.3f} m from the hip)")

