"""Rendering: pixels of frames (legs where the kinematics put them, frames that change, red frames
on a violation), the footfall diagram, and the GIF and MP4 writers."""
from pathlib import Path

import numpy as np
import pytest

import esm
from esm.check.trace import Trace
from esm.drawing.render import (
    SUPPORT_COLOUR,
    TRANSFER_COLOUR,
    VIOLATION_COLOUR,
    FrameRenderer,
    write_animation,
    write_footfall,
)
from esm.motion.gaitfile import load_gait
from esm.motion.walk import plan_walk

ROOT = Path(__file__).resolve().parent.parent
SIZE = (320, 240)


def rgb(hex_colour: str) -> np.ndarray:
    return np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])


def near(pixel: np.ndarray, colour: str, tol: int = 40) -> bool:
    return bool(np.abs(pixel[:3].astype(int) - rgb(colour)).max() <= tol)


@pytest.fixture(scope="module")
def biped_walk():
    return plan_walk(esm.load(ROOT / "specs/biped.esm").system(), load_gait(ROOT / "gaits/biped.toml"),
                     2.0, 10)


@pytest.fixture(scope="module")
def girard_walk():
    """The counterexample of biped-girard.esm: the left leg lifts, then the right leg too."""
    system = esm.load(ROOT / "specs/biped-girard.esm").system()
    from esm.check.product import Product

    product = Product(system)
    state, steps = product.initial(), []
    for event in ("alpha_E", "alpha_D"):
        step, state = next((st, n) for st, n in product.steps(state) if st.event == event)
        steps.append((step, state))
    return plan_walk(system, load_gait(ROOT / "gaits/biped.toml"), None, 10,
                     Trace(system, product.initial(), steps))


def test_frames_change_over_time(biped_walk):
    renderer = FrameRenderer(biped_walk.scene, SIZE)
    first = renderer.render(0).copy()
    later = renderer.render(7).copy()
    assert first.shape == (240, 320, 4)
    assert (np.abs(first.astype(int) - later.astype(int)).sum(axis=-1) > 60).sum() > 200


def test_legs_are_drawn_where_the_kinematics_put_them(biped_walk):
    renderer = FrameRenderer(biped_walk.scene, SIZE)
    scene = biped_walk.scene
    for frame in (2, 7, 13):
        image = renderer.render(frame)
        for leg in range(2):
            knee = scene.legs[leg][frame, 1]
            colour = TRANSFER_COLOUR if scene.airborne[leg, frame] else SUPPORT_COLOUR
            row, col = renderer.to_pixel(frame, knee)
            patch = image[max(row - 1, 0):row + 2, max(col - 1, 0):col + 2].reshape(-1, 4)
            # The far leg is drawn pale, so allow a blend of the leg colour with the sky.
            tol = 40 if not scene.far[leg] else 150
            assert any(near(p, colour, tol) for p in patch), (frame, leg, patch)
        # And the sky well away from the figure is still sky.
        assert near(image[30, 5], "#ffffff", 5)


def test_a_violating_frame_turns_red_and_the_figure_falls(girard_walk):
    scene = girard_walk.scene
    assert girard_walk.violations and girard_walk.violations[0].time == pytest.approx(0.5)
    first_bad = girard_walk.violations[0].frame
    renderer = FrameRenderer(scene, SIZE)
    assert near(renderer.render(first_bad - 1)[40, 5], "#ffffff", 5)
    assert near(renderer.render(first_bad)[40, 5], VIOLATION_COLOUR, 5)
    angles, _ = scene.fall_angles()
    assert angles[first_bad - 1] == 0 and angles[-1] > 1.0


def test_footfall_diagram_png(biped_walk, tmp_path):
    import imageio.v3 as iio

    path = tmp_path / "footfall.png"
    write_footfall(path, biped_walk.scene)
    image = iio.imread(path)
    assert image.shape[1] == 800
    support = np.all(np.abs(image[..., :3].astype(int) - rgb(SUPPORT_COLOUR)) < 10, axis=-1)
    assert support.sum() > 5000


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_writers_give_one_frame_per_call(biped_walk, tmp_path, suffix):
    renderer = FrameRenderer(biped_walk.scene, SIZE, strip=True)
    path = tmp_path / f"walk{suffix}"
    write_animation(path, renderer.render, 20, 10)
    frames = _read_all(path)
    assert len(frames) == 20
    assert frames[0].shape[:2] == (240, 320)
    assert not np.array_equal(frames[0], frames[10])
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind


def _read_all(path: Path) -> list:
    """Every frame of a GIF or MP4 as an RGB array."""
    if path.suffix == ".gif":
        import imageio.v3 as iio

        return list(iio.imread(path, index=None))
    import subprocess

    import imageio_ffmpeg

    # ffmpeg decodes to raw RGB on stdout (imageio-ffmpeg's reader leaves a pipe open).
    width, height = SIZE
    raw = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-loglevel", "error", "-i", str(path),
                          "-f", "rawvideo", "-pix_fmt", "rgb24", "-"], capture_output=True, check=True).stdout
    return list(np.frombuffer(raw, np.uint8).reshape(-1, height, width, 3))
