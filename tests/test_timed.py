"""Timed runs: the product picks the order, Girard's timing the instants; runs replay as traces."""
import json
from pathlib import Path

import numpy as np
import pytest

import esm
from esm.check.trace import load_trace, trace_from_dict
from esm.motion.timed import LegClock, Timing, schedule_trace, timed_run

ROOT = Path(__file__).resolve().parent.parent
BIPED_LEGS = [LegClock("P_E", "S_E", "T_E", "alpha_E", "beta_E", 0.5),
              LegClock("P_D", "S_D", "T_D", "alpha_D", "beta_D", 0.0)]
TIMING = Timing(period=1.0, support_time=0.6)


def system(name: str):
    return esm.load(ROOT / "specs" / f"{name}.esm").system()


def lifts_and_touchdowns(run):
    return [(round(e.time, 9), e.leg, e.kind) for e in run.events]


def test_biped_follows_the_controller_at_girards_instants():
    run = timed_run(system("biped"), BIPED_LEGS, TIMING, 2.0)
    # The controller lifts the right leg first; each leg is up for 0.4 s (8.3) and down for
    # 0.6 s (8.1) between its lifts.
    assert lifts_and_touchdowns(run)[:8] == [
        (0.0, 1, "lift"), (0.4, 1, "touchdown"), (0.5, 0, "lift"), (0.9, 0, "touchdown"),
        (1.0, 1, "lift"), (1.4, 1, "touchdown"), (1.5, 0, "lift"), (1.9, 0, "touchdown")]
    assert run.stalled_at is None


def test_phases_have_girards_durations():
    run = timed_run(system("biped"), BIPED_LEGS, TIMING, 5.0)
    for leg in range(2):
        for phase in run.phases(leg)[1:-1]:
            length = phase.end - phase.start
            assert length == pytest.approx(0.4 if phase.airborne else 0.6)


def test_times_never_decrease_and_zero_time_steps_do_not_stall_time():
    run = timed_run(system("biped"), BIPED_LEGS, TIMING, 20.0)
    times = np.array(run.trace.times)
    assert np.all(np.diff(times) >= 0)
    assert times[-1] >= 19.5  # the polling loops neither hung the run nor stopped the clock
    # Each instant holds a bounded number of zero-time steps (no polling loop unrolled).
    _, counts = np.unique(np.round(times, 9), return_counts=True)
    assert counts.max() <= 4


def test_timed_run_replays_through_the_product(tmp_path):
    s = system("biped")
    run = timed_run(s, BIPED_LEGS, TIMING, 3.0)
    path = tmp_path / "run.json"
    path.write_text(run.trace.to_json())
    replayed = load_trace(str(path), s)
    assert replayed.states == run.trace.states
    assert replayed.times == pytest.approx(run.trace.times)


def test_family_spec_wave_order():
    s = system("quadruped-wave")
    legs = [LegClock(f"Leg[{i}]", "S", "T", f"alpha[{i}]", f"beta[{i}]", i / 4) for i in range(4)]
    run = timed_run(s, legs, Timing(1.2, 0.96), 2.4)
    lifts = [(round(e.time, 9), e.leg) for e in run.events if e.kind == "lift"]
    assert lifts[:5] == [(0.0, 0), (0.3, 1), (0.6, 2), (0.9, 3), (1.2, 0)]
    assert trace_from_dict(s, json.loads(run.trace.to_json())).states == run.trace.states


def test_controller_that_never_lets_a_leg_lift_stalls_instead_of_hanging():
    spec = esm.loads("""
esm Leg {
  activity x : {S, T} = S
  channels c, m
  events alpha, beta
  actions {
    S -> T : c?alpha
    T -> S : beta
    S -> S : m!x
    T -> T : m!x
  }
}
esm Boss {                      # polls the leg forever and never commands a lift
  activity b : {Ask, Wait} = Ask
  data y : {S, T} = T
  channels c, m
  events alpha
  actions {
    Ask -> Wait : m?y
    Wait -> Ask : [y = S]
    Wait -> Ask : [y = T]
    Wait -> Wait : [y = T] c!alpha
  }
}
system Stuck = Leg || Boss
""")
    legs = [LegClock("Leg", "S", "T", "alpha", "beta", 0.0)]
    run = timed_run(spec.system(), legs, TIMING, 5.0)
    assert run.events == [] and run.stalled_at == 0.0
    assert len(run.trace.steps) == 0


def test_schedule_a_counterexample():
    s = system("biped-girard")
    product_steps = []
    from esm.check.product import Product

    product = Product(s)
    state = product.initial()
    for event in ("alpha_E", "alpha_D"):
        step, state = next((st, n) for st, n in product.steps(state) if st.event == event)
        product_steps.append((step, state))
    from esm.check.trace import Trace

    trace = Trace(s, product.initial(), product_steps)
    run = schedule_trace(trace, BIPED_LEGS, TIMING)
    # Left may lift at its phase, 0.5 s; the right leg was ready at 0 but comes after it.
    assert run.trace.times == [0.5, 0.5]
    assert run.duration == pytest.approx(1.5)
    idx = run.state_indices(np.array([0.0, 0.49, 0.5, 1.0]))
    assert list(idx) == [0, 0, 2, 2]


def test_girards_rules_alone_let_both_legs_up_with_overlapping_phases():
    s = system("biped-girard")
    legs = [BIPED_LEGS[0], LegClock("P_D", "S_D", "T_D", "alpha_D", "beta_D", 0.3)]
    legs[0] = LegClock("P_E", "S_E", "T_E", "alpha_E", "beta_E", 0.0)
    run = timed_run(s, legs, TIMING, 1.0)
    both_up = [state for state in run.trace.states
               if s.activity_of(state, "P_E") == "T_E" and s.activity_of(state, "P_D") == "T_D"]
    assert both_up  # right lifts at 0.3 s while left is up until 0.4 s


# The hand's `spun` is a sync event the body also takes while held (a self-loop): there it ends no
# mode, so it takes no time and lets the hand go on to start the spin.
HELD_SPIN = """
sync spun
esm BODY {
  activity motion : {Held, SpinUp, Free} = Held
  channels go
  events start, spun
  actions {
    Held -> SpinUp : go?start
    Held -> Held : spun
    SpinUp -> Free : spun
    Free -> Free : spun
  }
}
esm HAND {
  activity hand : {Ready, Set, Done} = Ready
  channels go
  events start, spun
  actions {
    Ready -> Set : spun
    Set -> Done : go!start
    Done -> Done : spun
  }
}
system Tumble = BODY || HAND
"""
SPIN_SCENE = """
[actors.box]
kind = "rotating-body"
machine = "BODY"
mass = 2.0
size = [1.0, 0.6, 0.25]
step = 0.005
[actors.box.modes.SpinUp]
torque = [0, 0.6, 0]
until = "after"
after = 1.0
event = "spun"
"""


def test_an_actors_event_outside_its_mode_takes_no_time():
    from esm.actors.scenefile import parse_scene
    from esm.actors.stage import plan_scene

    play = plan_scene(esm.loads(HELD_SPIN).system(), parse_scene(SPIN_SCENE, "s.toml"), 2.0, 5)
    assert [(e.kind, round(e.time, 9)) for e in play.events] == [("spun", 1.0)]
    steps = [(step.event, t) for (step, _), t in zip(play.trace.steps, play.trace.times)]
    assert steps[:3] == [("spun", 0.0), ("start", 0.0), ("spun", 1.0)]
