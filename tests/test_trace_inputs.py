"""Trace files (`--trace`) with bad fields are exit 2 with the step, the field and its line:col;
never exit 70, and never silently accepted (an empty `{}` step used to match any step)."""
import json
from pathlib import Path

import pytest

import esm
from esm.base.errors import InputError
from esm.check.trace import load_trace
from esm.cli import main

ROOT = Path(__file__).resolve().parent.parent
SPEC = str(ROOT / "specs/biped-girard.esm")
GAIT = str(ROOT / "gaits/biped.toml")


@pytest.fixture(scope="module")
def system():
    return esm.load(SPEC).system()


@pytest.fixture(scope="module")
def good(system) -> dict:
    """A counterexample with times, as `esm animate --trace-out` writes it."""
    from esm.motion.gaitfile import load_gait
    from esm.motion.walk import plan_walk

    walk = plan_walk(system, load_gait(GAIT), 1.0, 5)
    return json.loads(walk.trace.to_json())


def write(tmp_path, data) -> str:
    path = tmp_path / "t.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data, indent=2))
    return str(path)


def changed(good: dict, step: int, field: str, value) -> dict:
    data = json.loads(json.dumps(good))
    data["steps"][step - 1][field] = value
    return data


def refusal(tmp_path, system, data) -> str:
    with pytest.raises(InputError) as info:
        load_trace(write(tmp_path, data), system)
    return str(info.value)


def line_col(text: str, needle: str, nth: int = 1) -> tuple[int, int]:
    at = -1
    for _ in range(nth):
        at = text.index(needle, at + 1)
    line = text.count("\n", 0, at) + 1
    return line, at - (text.rfind("\n", 0, at) + 1) + 1


def test_the_good_trace_replays(tmp_path, system, good):
    trace = load_trace(write(tmp_path, good), system)
    assert len(trace) == len(good["steps"]) and trace.times is not None


@pytest.mark.parametrize("field, value, message", [
    ("actions", None, "`actions` must be a non-empty list of actions"),
    ("actions", "abc", "`actions` must be a non-empty list of actions"),
    ("actions", [{"machine": "P_E"}], "`actions` must be a non-empty list of actions"),
    ("machines", 5, "`machines` must be a non-empty list of machine names"),
    ("state", [1], "`state` must be an object"),
    ("time", "abc", "`time` must be a number of seconds"),
    ("time", float("nan"), "`time` must be a finite number"),
    ("time", float("inf"), "`time` must be a finite number"),
    ("time", -1, "`time` must not be negative"),
    ("time", True, "`time` must be a number of seconds"),
    ("index", 7, "`index` is 7"),
    ("kind", "weird", "`kind` must be"),
])
def test_a_bad_field_names_the_step_the_field_and_its_place(tmp_path, system, good, field, value, message):
    data = changed(good, 2, field, value)
    text = json.dumps(data, indent=2)
    message_seen = refusal(tmp_path, system, text)
    line, col = line_col(text, f'"{field}"', nth=2)
    assert message in message_seen and "step 2" in message_seen
    assert message_seen.startswith(f"{tmp_path / 't.json'}:{line}:{col}: ")


def test_times_must_not_go_back(tmp_path, system, good):
    data = changed(good, 1, "time", good["steps"][1]["time"] + 0.5)
    assert "before step 1" in refusal(tmp_path, system, data)


def test_a_time_of_1e300_is_refused_with_exit_2_not_70(tmp_path, capsys, good):
    data = changed(good, len(good["steps"]), "time", 1e300)
    path = write(tmp_path, data)
    assert main(["animate", SPEC, "--gait", GAIT, "--trace", path, "-o", str(tmp_path / "w.gif"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "frames" in err and "internal error" not in err


def test_empty_steps_are_refused(tmp_path, system, good):
    data = dict(good, steps=[{}] * 100_000)
    message = refusal(tmp_path, system, data)
    assert "step 1" in message and "missing `machines`" in message


@pytest.mark.parametrize("top, value, message", [
    ("steps", None, "\"steps\" must be a list"),
    ("steps", {"a": 1}, "\"steps\" must be a list"),
    ("loop_start", "x", "\"loop_start\" must be"),
    ("loop_start", 99, "\"loop_start\" must be"),
    ("violation", 3, "\"violation\" must be"),
])
def test_top_level_fields_are_checked(tmp_path, system, good, top, value, message):
    assert message in refusal(tmp_path, system, dict(good, **{top: value}))


def test_missing_steps_is_refused(tmp_path, system, good):
    data = {k: v for k, v in good.items() if k != "steps"}
    assert "missing \"steps\"" in refusal(tmp_path, system, data)


@pytest.mark.parametrize("deep", ["[" * 100_000 + "]" * 100_000, '{"a": ' * 5000 + "1" + "}" * 5000])
def test_deep_json_nesting_is_a_positioned_error(tmp_path, system, deep):
    text = '{"format": "esm-trace/1",\n "steps": ' + deep + "}"
    message = refusal(tmp_path, system, text)
    assert "nested" in message and message.startswith(f"{tmp_path / 't.json'}:2:")


def test_animate_with_a_null_actions_trace_exits_2(tmp_path, capsys, good):
    path = write(tmp_path, changed(good, 1, "actions", None))
    assert main(["animate", SPEC, "--gait", GAIT, "--trace", path, "-o", str(tmp_path / "w.gif"), "-q"]) == 2
    assert "step 1: `actions`" in capsys.readouterr().err


def test_a_5000_digit_integer_is_a_positioned_error_with_exit_2_not_70(tmp_path, capsys, system, good):
    """Python refuses to read an integer of more than 4,300 digits (a ValueError without a place):
    the same rule as gait files, the number's line and column."""
    text = json.dumps(good, indent=2).replace('"index": 2,', '"index": ' + "9" * 5000 + ",", 1)
    line, col = line_col(text, "9" * 5000)
    message = refusal(tmp_path, system, text)
    assert message.startswith(f"{tmp_path / 't.json'}:{line}:{col}: a number too long to read")
    code = main(["diagram", SPEC, "--trace", write(tmp_path, text), "-o", str(tmp_path / "d.dot"), "-q"])
    assert code == 2 and "internal error" not in capsys.readouterr().err
    quoted = json.dumps(good, indent=2).replace('"S_E"', '"' + "9" * 5000 + '"', 1)  # a string: no number
    assert "too long" not in refusal(tmp_path, system, quoted)


@pytest.fixture(scope="module")
def loose():
    """The loose biped's late landing: 5 ticks, alpha_D, then 46 ticks as one step."""
    spec = esm.load(str(ROOT / "specs/biped-timed-loose.esm"))
    trace = spec.check(properties=["right_lands_in_time"]).verdict("right_lands_in_time").violation.trace
    return spec.system(), trace


@pytest.mark.parametrize("step, value, message", [
    (3, 0, "`ticks` must be a whole number of ticks, 1 or more, not 0"),
    (3, True, "`ticks` must be a whole number of ticks, 1 or more, not true"),
    (3, "5", "`ticks` must be a whole number of ticks"),
    (2, 1, "`ticks` is for a step of `\"kind\": \"tick\"`"),
    (1, 3, "`ticks` is 3, but the label says `5 ticks`"),  # 3 ticks do not lead to the state after 5
])
def test_a_folded_run_of_ticks_is_checked(tmp_path, loose, step, value, message):
    system, trace = loose
    good = trace.to_dict()
    assert [s.get("ticks") for s in good["steps"]] == [5, None, 46]
    assert load_trace(write(tmp_path, good), system).states == trace.states
    refused = refusal(tmp_path, system, json.dumps(changed(good, step, "ticks", value), indent=2))
    assert message in refused and f"step {step}" in refused


def test_a_run_of_ticks_whose_count_disagrees_with_its_label_names_the_count(tmp_path, loose):
    """`"ticks": 3` on a step labelled "5 ticks" was refused as "`5 ticks` is not a step": the
    field that is wrong is named, with which of the two is replayed; no `ticks` is 1 tick."""
    system, trace = loose
    good = trace.to_dict()
    text = json.dumps(changed(good, 1, "ticks", 3), indent=2)
    refused = refusal(tmp_path, system, text)
    assert "step 1: `ticks` is 3, but the label says `5 ticks`: the `ticks` count is what is replayed" \
        in refused and "is not a step" not in refused
    line, col = line_col(text, '"ticks": 3')
    assert refused.startswith(f"{tmp_path / 't.json'}:{line}:{col}:")  # at `ticks` itself
    del good["steps"][0]["ticks"]
    assert "step 1: there is no `ticks` (so 1 tick), but the label says `5 ticks`" in \
        refusal(tmp_path, system, json.dumps(good, indent=2))


def test_a_trace_with_one_step_per_tick_still_replays(tmp_path, loose):
    """Traces written before runs were folded (and timed runs) have a step per tick."""
    from esm.check.trace import Trace, unfolded_ticks

    system, trace = loose
    ticks = [step for number, step in unfolded_ticks(trace) if number == 1]
    single = Trace(system, trace.initial, ticks + trace.steps[1:])
    back = load_trace(write(tmp_path, single.to_dict()), system)
    assert [(s.kind, s.repeat) for s, _ in back.steps] == [("tick", 1)] * 5 + [("sync", 1), ("tick", 46)]
    assert back.states[-1] == trace.states[-1] and back.times[-1] == trace.times[-1]
