"""`esm animate` end to end through `esm.cli.main`: exit codes, messages, frame counts, outputs."""
import json
from pathlib import Path

import numpy as np
import pytest

import esm
from esm.check.trace import load_trace
from esm.cli import main

ROOT = Path(__file__).resolve().parent.parent
SPEC = str(ROOT / "specs/biped.esm")
GAIT = str(ROOT / "gaits/biped.toml")


def animate(*args: str) -> int:
    return main(["animate", *args])


def gif_frames(path: Path) -> list:
    import imageio.v3 as iio

    return list(iio.imread(path, index=None))


def test_biped_walk_gif_has_duration_times_fps_frames(tmp_path, capsys):
    out = tmp_path / "walk.gif"
    assert animate(SPEC, "--gait", GAIT, "-o", str(out), "--duration", "1.5", "--fps", "8",
                   "--size", "160x120") == 0
    frames = gif_frames(out)
    assert len(frames) == 12 and frames[0].shape[:2] == (120, 160)
    assert "largest IK residual" in capsys.readouterr().err


def test_trace_out_replays_and_footfall_and_strip(tmp_path):
    run_json, footfall = tmp_path / "run.json", tmp_path / "ff.png"
    assert animate(SPEC, "--gait", GAIT, "-o", str(tmp_path / "w.mp4"), "--duration", "2",
                   "--fps", "5", "--size", "160x120", "--strip", "--trace-out", str(run_json),
                   "--footfall", str(footfall), "-q") == 0
    system = esm.load(SPEC).system()
    trace = load_trace(str(run_json), system)
    assert trace.times is not None and trace.times[-1] <= 2.0 + 1e-9
    assert [s.event for s, _ in trace.steps if s.event][:3] == ["alpha_D", "beta_D", "alpha_E"]
    assert footfall.stat().st_size > 1000
    # `esm check` reads the same format (its trace replay is the same code path).
    assert json.loads(run_json.read_text())["format"] == "esm-trace/1"


def test_counterexample_trace_is_animated_and_reported(tmp_path, capsys):
    cex = tmp_path / "cex.json"
    girard = str(ROOT / "specs/biped-girard.esm")
    assert main(["check", girard, "--trace-out", str(cex)]) == 1
    capsys.readouterr()
    out = tmp_path / "fall.gif"
    assert animate(girard, "--gait", GAIT, "-o", str(out), "--trace", str(cex), "--fps", "10",
                   "--size", "160x120") == 1
    err = capsys.readouterr().err
    assert "frame 5 (t = 0.500 s) violates property `never_both_in_transfer`" in err
    frames = gif_frames(out)
    assert len(frames) == 15  # one period past the last step, at 10 fps
    corner = [f[20, 3].astype(int) for f in frames]
    assert np.abs(corner[4] - [255, 255, 255]).max() < 8  # before: white
    assert corner[5][0] > 200 and corner[5][1] < 200  # from the failing frame on: red


def test_a_timed_run_that_violates_exits_1(tmp_path, capsys):
    gait = tmp_path / "overlap.toml"
    gait.write_text(Path(GAIT).read_text().replace("phase = 0.5", "phase = 0.3"))
    girard = str(ROOT / "specs/biped-girard.esm")
    assert animate(girard, "--gait", str(gait), "-o", str(tmp_path / "x.gif"), "--fps", "10",
                   "--size", "160x120", "-q") == 1
    assert "violates property `never_both_in_transfer`" in capsys.readouterr().err


def test_bad_gait_exits_2_with_position(tmp_path, capsys):
    gait = tmp_path / "bad.toml"
    gait.write_text(Path(GAIT).read_text().replace('machine = "P_D"', 'machine = "P_X"'))
    assert animate(SPEC, "--gait", str(gait), "-o", str(tmp_path / "x.gif")) == 2
    err = capsys.readouterr().err
    line = next(i for i, l in enumerate(gait.read_text().splitlines(), 1) if "P_X" in l)
    assert f"bad.toml:{line}:1: error: leg `right`: system `Biped` has no machine `P_X`" in err
    assert "did you mean `P_D`?" in err and "Traceback" not in err
    assert not (tmp_path / "x.gif").exists()


def test_unreachable_foot_names_the_leg_and_the_time(tmp_path, capsys):
    gait = tmp_path / "slow.toml"
    # The gait's own check passes, but a leg held down twice as long as planned cannot reach.
    text = Path(GAIT).read_text().replace("phase = 0.5", "phase = 0.99")
    gait.write_text(text)
    code = animate(SPEC, "--gait", str(gait), "-o", str(tmp_path / "x.gif"), "--fps", "10")
    err = capsys.readouterr().err
    assert code == 2
    assert "leg `left`: the foot target at t = " in err and "out of reach" in err


@pytest.mark.parametrize("args, message", [
    (["-o", "walk.avi"], "name the output walk.gif or walk.mp4"),
    (["-o", "walk.mp4", "--size", "161x120"], "needs an even width and height"),
])
def test_bad_options_exit_2(tmp_path, capsys, args, message):
    args = [a if not a.startswith("walk") else str(tmp_path / a) for a in args]
    assert animate(SPEC, "--gait", GAIT, *args) == 2
    assert message in capsys.readouterr().err


def test_bad_size_is_a_usage_error(capsys):
    try:  # argparse exits with 2; `main` may turn that into a return value
        code = animate(SPEC, "--gait", GAIT, "-o", "w.gif", "--size", "big")
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    assert "WIDTHxHEIGHT" in capsys.readouterr().err


def test_interrupted_render_says_how_far_it_got_and_writes_nothing(tmp_path, capsys, monkeypatch):
    import esm.drawing.render as render

    def interrupt_after_three(path, frames, count, fps, on_frame=None):
        for i in range(3):
            frames(i)
            on_frame(i)
        raise KeyboardInterrupt

    monkeypatch.setattr(render, "write_animation", interrupt_after_three)
    out = tmp_path / "walk.gif"
    code = animate(SPEC, "--gait", GAIT, "-o", str(out), "--duration", "1", "--size", "160x120")
    err = capsys.readouterr().err
    assert code == 130
    assert "interrupted after 3 of 30 frames" in err and not out.exists()


def test_a_sync_lift_taken_while_the_other_leg_loops_in_the_air_walks(tmp_path, capsys):
    """The right leg accepts `up` in the air (T_D -> T_D), so the left lifts at its phase."""
    spec = tmp_path / "up.esm"
    spec.write_text("""sync up
esm P_E { activity x : {S_E, T_E} = S_E
  events up, beta_E
  actions { S_E -> T_E : up ; T_E -> T_E : up ; T_E -> S_E : beta_E } }
esm P_D { activity x : {S_D, T_D} = T_D
  events up, beta_D
  actions { S_D -> T_D : up ; T_D -> T_D : up ; T_D -> S_D : beta_D } }
system W = P_E || P_D
""")
    gait = tmp_path / "up.toml"
    gait.write_text(Path(GAIT).read_text().replace('"alpha_E"', '"up"').replace('"alpha_D"', '"up"')
                    .replace("phase = 0.5", "phase = 0.1"))
    run_json = tmp_path / "run.json"
    assert animate(str(spec), "--gait", str(gait), "-o", str(tmp_path / "x.gif"), "--fps", "5",
                   "--size", "64x64", "--trace-out", str(run_json)) == 0
    trace = load_trace(str(run_json), esm.load(str(spec)).system())
    assert trace.steps[0][0].event == "up" and trace.times[0] == pytest.approx(0.1)
    err = capsys.readouterr().err
    # Later the right leg, down from 0.4 s, waits for the left's lift at 1.1 s: both are said.
    assert ("legs P_E (phase 0.1), P_D (phase 0) lift together by sync event `up`: the step waits "
            "until each is due, so P_D lifts 0.1 s late (first at t = 1.1 s)") in err
    assert "leg P_D: on the ground from 0.4 s to 1.1 s (0.7 s), not the gait's support time 0.6 s" in err
