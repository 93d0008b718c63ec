"""Every leg that a step lifts gets its own transfer, from the gait, whichever step lifts it: a
handshake (one leg), a sync event (a tripod, a diagonal pair) or a broadcast (every leg ready)."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import esm
from esm.check.trace import Trace
from esm.motion.gaitfile import load_gait
from esm.motion.gaitfile import parse_gait
from esm.motion.timed import (LegClock, Timing, schedule_trace, support_mismatches, timed_run,
                              transfer_mismatches)
from esm.motion.walk import leg_clocks, plan_walk, timing_of

ROOT = Path(__file__).resolve().parent.parent

# (spec, gait, how the controller lifts the legs)
WALKS = [
    ("biped", "biped", "handshake"),
    ("hexapod-tripod", "hexapod-tripod", "handshake"),
    ("quadruped-wave", "quadruped-wave", "handshake"),
    ("hexapod-tripod-sync", "hexapod-tripod-sync", "sync"),
    ("quadruped-trot", "quadruped-trot", "sync"),
]

# Two legs lifted by one broadcast `go!up`: every leg whose receive is enabled takes part.
BROADCAST = """
broadcast go
esm Leg[i : 0..1] {
  activity x : {S, T} = S
  channels go
  events up, land[i]
  actions {
    S -> T : go?up
    T -> S : land[i]
  }
}
esm Controller {
  activity k : {Lift, Wait} = Lift
  channels go
  events up
  actions {
    Lift -> Wait : go!up
    Wait -> Lift : [true]
  }
}
system Pair = Leg || Controller
"""
BROADCAST_LEGS = [LegClock("Leg[0]", "S", "T", "up", "land[0]", 0.0),
                  LegClock("Leg[1]", "S", "T", "up", "land[1]", 0.2)]
TIMING = Timing(period=1.0, support_time=0.6)


def load_walk(spec: str, gait: str):
    return esm.load(ROOT / "specs" / f"{spec}.esm").system(), load_gait(ROOT / "gaits" / f"{gait}.toml")


def lifts(run, leg):
    return [round(e.time, 9) for e in run.events if e.leg == leg and e.kind == "lift"]


@pytest.mark.parametrize("spec, gait, how", WALKS, ids=[w[0] for w in WALKS])
def test_every_transfer_of_the_run_is_the_gaits(spec, gait, how):
    system, g = load_walk(spec, gait)
    run = timed_run(system, leg_clocks(g), timing_of(g), 4 * g.period)
    assert transfer_mismatches(run, timing_of(g)) == [] and support_mismatches(run, timing_of(g)) == []
    assert plan_walk(system, g, 4 * g.period, 5).warnings == []
    for leg in range(len(g.legs)):  # every leg walks: at least three transfers in four periods
        assert len([p for p in run.phases(leg) if p.airborne and p.end is not None]) >= 3


def test_a_sync_step_lifts_a_whole_tripod_and_each_leg_lands_after_its_transfer():
    system, gait = load_walk("hexapod-tripod-sync", "hexapod-tripod-sync")
    walk = plan_walk(system, gait, 1.6, 10)
    assert transfer_mismatches(walk.run, timing_of(gait)) == []
    times = {}
    for (step, _), time in zip(walk.trace.steps, walk.trace.times):
        times.setdefault(step.event, time)
    assert times["lift_even"] == 0.0 and times["lift_odd"] == pytest.approx(0.4)
    for i in range(3):  # not at the instant of lift_even, as when only Even[0] was timed
        assert times[f"land_even[{i}]"] == pytest.approx(gait.transfer_time)
        assert times[f"land_odd[{i}]"] == pytest.approx(0.4 + gait.transfer_time)
    # What is drawn: the whole tripod in the air for the transfer time.
    even = [k for k, leg in enumerate(gait.legs) if leg.machine.startswith("Even")]
    assert walk.motion.airborne[even][:, 1:3].all()  # frames at 0.1 s and 0.2 s
    assert not walk.motion.airborne[even][:, 4].any()  # 0.4 s: landed at 0.36 s


def test_a_broadcast_lifts_every_ready_leg_once_the_last_is_due():
    run = timed_run(esm.loads(BROADCAST).system(), BROADCAST_LEGS, TIMING, 3.0)
    assert transfer_mismatches(run, TIMING) == []
    # Leg[1] may lift from 0.2 s: the broadcast that lifts both waits for it.
    assert lifts(run, 0) == lifts(run, 1) == [0.2, 1.2, 2.2]


def test_a_timed_spec_gives_each_leg_of_a_sync_lift_its_transfer():
    # The spec lets a foot land at once (`within [0, 30]`): Girard's timing keeps it up 0.3 s.
    text = (ROOT / "specs/quadruped-trot.esm").read_text().replace(
        "T -> S : land[i] { down := down + 1 }", "T -> S : land[i] { down := down + 1 } within [0, 30]")
    system = esm.loads("timeunit 10 ms\n" + text).system()
    assert system.timed
    _, gait = load_walk("quadruped-trot", "quadruped-trot")
    run = timed_run(system, leg_clocks(gait), timing_of(gait), 1.6)
    assert transfer_mismatches(run, timing_of(gait)) == []
    assert lifts(run, 0) == lifts(run, 2) and len(lifts(run, 2)) >= 2


def test_scheduling_a_trace_times_every_leg_a_sync_step_lifts():
    system, gait = load_walk("quadruped-trot", "quadruped-trot")
    run = timed_run(system, leg_clocks(gait), timing_of(gait), 2.0)
    untimed = Trace(system, run.trace.initial, list(run.trace.steps))
    scheduled = schedule_trace(untimed, leg_clocks(gait), timing_of(gait))
    assert transfer_mismatches(scheduled, timing_of(gait)) == []
    assert scheduled.trace.times == pytest.approx(run.trace.times)


def test_the_check_names_a_leg_that_lands_at_the_instant_it_lifts():
    system, gait = load_walk("hexapod-tripod-sync", "hexapod-tripod-sync")
    run = timed_run(system, leg_clocks(gait), timing_of(gait), 1.0)
    # A run in which Even[1] lands at the instant the tripod lifts, as when only the first leg of
    # a sync lift was timed (here Even[0] too: the steps before it move to 0 s).
    times = list(run.trace.times)
    land = next(k for k, (step, _) in enumerate(run.trace.steps) if step.event == "land_even[1]")
    times[:land + 1] = [0.0] * (land + 1)
    broken = replace(run, trace=Trace(system, run.trace.initial, list(run.trace.steps), times))
    problems = transfer_mismatches(broken, timing_of(gait))
    assert any("leg Even[1]: in the air from 0 s to 0 s (0 s)" in p for p in problems), problems
    assert any("leg Even[1]: the run recorded transfers" in p for p in problems), problems
    # The recorded events alone give it away too, in order.
    events = [e for e in run.events if not (e.leg == 2 and e.kind == "touchdown" and e.time < 0.5)]
    problems = transfer_mismatches(replace(run, events=events), timing_of(gait))
    assert any("leg Even[1]: a lift at 0.8 s" in p and "while in the air" in p for p in problems), problems


def test_a_tolerance_lets_a_timed_spec_land_on_its_tick():
    run = timed_run(esm.loads(BROADCAST).system(), BROADCAST_LEGS, TIMING, 2.0)
    off = Timing(period=1.0, support_time=0.605)  # transfer 0.395 s against the run's 0.4 s
    assert transfer_mismatches(run, off) != []
    assert transfer_mismatches(run, off, tolerance=0.01) == []
    assert np.isclose(off.transfer_time, 0.395)


def test_the_trace_written_by_animate_replays_with_every_transfer_the_gaits(tmp_path):
    """`esm animate --trace-out`, read back and animated again with `--trace`: the same transfers."""
    from esm.check.trace import load_trace
    from esm.cli import main

    out = tmp_path / "run.json"
    assert main(["animate", str(ROOT / "specs/hexapod-tripod-sync.esm"), "--gait",
                 str(ROOT / "gaits/hexapod-tripod-sync.toml"), "-o", str(tmp_path / "walk.gif"),
                 "--duration", "1.6", "--fps", "5", "--size", "64x64", "--trace-out", str(out), "-q"]) == 0
    system, gait = load_walk("hexapod-tripod-sync", "hexapod-tripod-sync")
    trace = load_trace(str(out), system)
    lifts_at = [t for (step, _), t in zip(trace.steps, trace.times) if step.event == "lift_even"]
    lands_at = [t for (step, _), t in zip(trace.steps, trace.times) if step.event == "land_even[1]"]
    assert lifts_at[:2] == pytest.approx([0.0, 0.8]) and lands_at[:2] == pytest.approx([0.36, 1.16])
    replayed = plan_walk(system, gait, None, 5, trace)
    assert transfer_mismatches(replayed.run, timing_of(gait)) == []


def test_legs_of_one_sync_lift_with_different_phases_are_a_warning():
    system, gait = load_walk("quadruped-trot", "quadruped-trot")
    assert plan_walk(system, gait, 0.8, 5).warnings == []
    legs = [replace(leg, phase=0.1) if leg.name == "RF" else leg for leg in gait.legs]
    walk = plan_walk(system, replace(gait, legs=tuple(legs)), 1.6, 5)
    assert walk.warnings == ["legs Leg[0] (phase 0), Leg[2] (phase 0.1) lift together by sync event "
                             "`lift[0]`: the step waits until each is due, so Leg[0] lifts 0.08 s late "
                             "(first at t = 0.08 s)"]
    assert lifts(walk.run, 0) == lifts(walk.run, 2) == [0.08, 0.88]  # RF's instant, 0.1 × 0.8 s
    assert transfer_mismatches(walk.run, timing_of(gait)) == []


def biped(lift_E: str, lift_D: str, phase_E: float, phase_D: float, touchdowns: tuple[str, str] | None = None):
    """gaits/biped.toml with other lift events and phases (and touchdown events)."""
    text = (ROOT / "gaits/biped.toml").read_text().replace('"alpha_E"', f'"{lift_E}"').replace(
        '"alpha_D"', f'"{lift_D}"').replace("phase = 0.5", f"phase = {phase_E}").replace(
        "phase = 0.0", f"phase = {phase_D}")
    if touchdowns:
        text = text.replace('"beta_E"', f'"{touchdowns[0]}"').replace('"beta_D"', f'"{touchdowns[1]}"')
    return parse_gait(text, "biped.toml")


# L1 starts in the air and takes part in L0's lift there too (T -> T). By a handshake the send
# pairs with L0's receive, by a broadcast with every enabled receive; a sync takes both.
IN_THE_AIR = """
esm L0 { activity x : {S, T} = S
  channels c
  events up, land0
  actions { S -> T : RECEIVE ; T -> T : RECEIVE ; T -> S : land0 } }
esm L1 { activity x : {S, T} = T
  channels c
  events up, land1
  actions { S -> T : SEND ; T -> T : SEND ; T -> S : land1 } }
system H = L0 || L1
"""
IN_THE_AIR_LEGS = [LegClock("L0", "S", "T", "up", "land0", 0.1), LegClock("L1", "S", "T", "up", "land1", 0.5)]
HOW = {"handshake": ("", "c!up", "c?up"), "broadcast": ("broadcast c\n", "c!up", "c?up"),
       "sync": ("sync up\n", "up", "up")}


@pytest.mark.parametrize("how", HOW)
def test_a_lift_step_taken_by_another_leg_in_the_air_is_not_its_lift(how):
    head, send, receive = HOW[how]
    text = head + IN_THE_AIR.replace("SEND", send).replace("RECEIVE", receive)
    run = timed_run(esm.loads(text).system(), IN_THE_AIR_LEGS, TIMING, 2.0)
    # L0 lifts at its phase, while L1 (due to land at 0.4 s) takes part by its T -> T.
    assert lifts(run, 0) == [0.1, 1.1] and lifts(run, 1) == [1.1]
    assert [(e.leg, e.kind) for e in run.events if e.step == 0] == [(0, "lift")]
    assert transfer_mismatches(run, TIMING) == []


def test_a_timed_run_that_breaks_the_support_time_warns_and_names_the_controllers_bound():
    # The controller must lift a pair within 0.05 s of the other landing: a support of 0.4 s.
    text = (ROOT / "specs/quadruped-trot.esm").read_text().replace(
        "T -> S : land[i] { down := down + 1 }", "T -> S : land[i] { down := down + 1 } within [25, 35]"
    ).replace("lift[j] { down := N - 2 }", "lift[j] { down := N - 2 } within [0, 5]")
    system = esm.loads("timeunit 10 ms\n" + text).system()
    _, gait = load_walk("quadruped-trot", "quadruped-trot")
    walk = plan_walk(system, gait, 1.6, 5)
    assert walk.bounds[0].startswith(
        "leg Leg[0]: lift `S -> T : lift[0]` within [0 s, 0.05 s] by Controller "
        "`Pair[0] -> Pair[1] : [down = N] lift[0]` (waited 0–0.05 s); touchdown `T -> S : land[0]` "
        "within [0.25 s, 0.35 s] (waited 0.3 s); in the run: transfer 0.3 s, support 0.4 s")
    assert "leg Leg[0]: on the ground from 0.3 s to 0.7 s (0.4 s), not the gait's support time 0.5 s " \
           "(and 1 more like it)" in walk.warnings
    assert len(support_mismatches(walk.run, timing_of(gait))) == 6  # two each for Leg[0], Leg[2]
    assert transfer_mismatches(walk.run, timing_of(gait)) == []


BROADCAST_PAIR = """
broadcast go
esm P_E { activity x : {S_E, T_E} = S_E
  channels go
  events up, beta_E
  actions { S_E -> T_E : go!up ; T_E -> S_E : beta_E } }
esm P_D { activity x : {S_D, T_D} = S_D
  channels go
  events up, beta_D
  actions { S_D -> T_D : go?up ; T_D -> S_D : beta_D } }
system Q = P_E || P_D
"""
SWAP = """
sync swap
esm P_E { activity x : {S_E, T_E} = S_E
  events swap
  actions { S_E -> T_E : swap ; T_E -> S_E : swap } }
esm P_D { activity x : {S_D, T_D} = T_D
  events swap
  actions { T_D -> S_D : swap ; S_D -> T_D : swap } }
system W = P_E || P_D
"""


def test_a_broadcast_that_lifts_legs_of_different_phases_warns_as_a_sync_does():
    walk = plan_walk(esm.loads(BROADCAST_PAIR).system(), biped("up", "up", 0.2, 0.0), 3.0, 5)
    assert walk.warnings == ["legs P_E (phase 0.2), P_D (phase 0) lift together by broadcast `go!up`: the "
                             "step waits until each is due, so P_D lifts 0.2 s late (first at t = 0.2 s)"]


def test_a_step_that_lands_one_leg_and_lifts_another_says_so_and_warns_of_every_transfer():
    gait = biped("swap", "swap", 0.5, 0.0, touchdowns=("swap", "swap"))
    walk = plan_walk(esm.loads(SWAP).system(), gait, 3.0, 5)
    # One step lands P_D and lifts P_E: P_E is in the air until P_D may lift again, 0.6 s.
    assert lifts(walk.run, 0) == [0.5, 1.7, 2.9] and lifts(walk.run, 1) == [1.1, 2.3]
    assert walk.warnings == [
        "leg P_D (phase 0) lands and leg P_E (phase 0.5) lifts together by sync event `swap`: the step "
        "waits until each is due, so P_D lands 0.1 s late (first at t = 0.5 s; 5 such steps)",
        "leg P_E: in the air from 0.5 s to 1.1 s (0.6 s), not the gait's transfer time 0.4 s (and 1 more like it)",
        "leg P_D: in the air from 0 s to 0.5 s (0.5 s), not the gait's transfer time 0.4 s (and 2 more like it)"]
    assert [e.kind for e in walk.run.events if e.leg == 0][:2] == ["lift", "touchdown"]
