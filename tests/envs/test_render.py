"""Rendering: the fast frame renderer, render modes, RecordVideo, and the figure geometry."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import auvbench  # noqa: F401  (registers the ids)
from auvbench.envs.obstacles import Cuboid, Sphere, UShape, euler_to_rotation
from auvbench.envs.render import SceneRenderer, cup_mouth, plot_paths, section, view_angles
from auvbench.envs.tasks import make_task


def _area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def test_section_of_a_sphere_is_the_circle_of_the_cut() -> None:
    s = Sphere((1.0, 2.0, 5.0), 2.0)
    (at_centre,) = section(s, 5.0)
    assert np.allclose(np.linalg.norm(at_centre - [1.0, 2.0], axis=1), 2.0)
    (off,) = section(s, 6.5)  # radius sqrt(4 - 1.5^2)
    assert np.allclose(np.linalg.norm(off - [1.0, 2.0], axis=1), math.sqrt(4.0 - 2.25))
    assert section(s, 7.1) == []


def test_section_of_a_box_has_its_cross_section_area() -> None:
    half = (1.0, 0.5, 2.0)
    box = Cuboid((3.0, 4.0, 6.0), half, euler_to_rotation(yaw=0.7))
    (poly,) = section(box, 6.3)
    assert _area(poly) == pytest.approx(4.0 * half[0] * half[1], rel=1e-9)
    assert section(box, 8.5) == []
    tilted = Cuboid((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), euler_to_rotation(pitch=math.pi / 4))
    (cut,) = section(tilted, 0.0)  # through the centre of a box pitched 45 deg: 2 sqrt 2 x 2
    assert _area(cut) == pytest.approx(2.0 * math.sqrt(2.0) * 2.0, rel=1e-9)


def test_cup_mouth_is_the_rim_of_the_open_face() -> None:
    cup = UShape((10.0, 10.0, 7.5), (-1.0, -1.0, -0.75))
    m = cup_mouth(cup)
    assert np.allclose(m[0], m[-1])
    # the rim's corners lie on the walls' inner edges; the mouth's centre is free water
    assert np.allclose(cup.signed_distance(m[:4]), 0.0, atol=1e-9)
    centre = m[:4].mean(0) - 0.1 * np.asarray(cup.opening)
    assert cup.signed_distance(centre[None])[0] > 1.0
    sides = np.linalg.norm(np.diff(m, axis=0), axis=1)
    assert np.allclose(sorted(sides), [cup.inner_height] * 2 + [cup.inner_width] * 2)


def test_view_looks_into_the_cup_mouth() -> None:
    for opening in [(-1.0, -1.0, -0.75), (1.0, 0.0, 0.0), (0.0, 1.0, 0.3)]:
        cup = UShape((10.0, 10.0, 7.5), opening)
        scene = make_task("UTrap", randomize=False).sample(np.random.default_rng(0))
        scene = dataclasses.replace(scene, obstacles=(cup,))
        elev, azim = np.radians(view_angles(scene))
        # camera direction in the displayed frame, whose y and z axes are inverted
        eye = np.array([np.cos(elev) * np.cos(azim), -np.cos(elev) * np.sin(azim), -np.sin(elev)])
        assert eye @ np.asarray(cup.opening) > math.cos(math.radians(25.0))


@pytest.fixture(scope="module")
def utrap() -> tuple:
    task = make_task("UTrap", randomize=False)
    return task, task.sample(np.random.default_rng(0))


def _pixel(renderer: SceneRenderer, point: np.ndarray) -> tuple[int, int]:
    """Image row and column of the projected 3D ``point``."""
    xy = renderer._project(np.asarray(point, float)[None])[0]
    x, y = renderer.ax.transData.transform(xy)
    return int(round(renderer.fig.bbox.height - y)), int(round(x))


def test_frames_show_the_vehicle_and_do_not_keep_old_ones(utrap: tuple) -> None:
    task, scene = utrap
    r = SceneRenderer(task, scene)
    a = np.array([[0.0, 0.0, 0.0], [3.0, 3.0, 2.0]])
    b = np.vstack([a, [[6.0, 5.0, 4.0]]])
    fa, fb = r.frame(a, np.zeros(2), 0.2), r.frame(b, np.zeros(2), 0.4)
    assert fa.shape == fb.shape == (480, 640, 3) and fa.dtype == fb.dtype == np.uint8
    row, col = _pixel(r, b[-1])
    blue = np.array([31, 119, 180])  # tab:blue, the vehicle's marker
    assert np.abs(fb[row, col].astype(int) - blue).max() < 40
    assert np.abs(fa[row, col].astype(int) - blue).max() > 60  # not there one step before
    assert (np.abs(fa.astype(int) - fb.astype(int)).sum(-1) > 30).sum() > 50
    # a frame redrawn after another equals the same frame of a fresh renderer, bit for bit
    again = r.frame(a, np.zeros(2), 0.2)
    assert np.array_equal(again, fa)
    assert np.array_equal(SceneRenderer(task, scene).frame(a, np.zeros(2), 0.2), fa)


def test_rgb_array_render_reuses_one_figure() -> None:
    env = gym.make("auvbench/UTrap-v0", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    renderer = env.unwrapped._renderer
    env.step(np.array([0.5, 0.0], np.float32))
    second = env.render()
    assert env.unwrapped._renderer is renderer
    assert first.shape == second.shape == (480, 640, 3) and second.dtype == np.uint8
    assert not np.array_equal(first, second)
    env.reset(seed=1)  # a new scene, a new figure
    env.render()
    assert env.unwrapped._renderer is not renderer
    env.close()
    assert env.unwrapped._renderer is None


def test_render_fps_follows_dt() -> None:
    assert gym.make("auvbench/GNRON-v0").metadata["render_fps"] == 10
    assert gym.make("auvbench/GNRON-v0", dt=0.05).metadata["render_fps"] == 20
    assert set(gym.make("auvbench/GNRON-v0").metadata["render_modes"]) == {"human", "rgb_array"}
    with pytest.raises(ValueError, match="render_mode"):
        gym.make("auvbench/GNRON-v0", render_mode="ansi")


def test_human_mode_under_agg_does_not_crash() -> None:
    import matplotlib.pyplot as plt

    plt.switch_backend("Agg")  # headless: the window is an off-screen canvas
    before = set(plt.get_fignums())
    env = gym.make("auvbench/GNRON-v0", render_mode="human", dt=0.5)  # 2 fps: short waits
    env.reset(seed=0)
    for _ in range(2):
        env.step(np.array([0.3, 0.0], np.float32))
    assert env.render() is None
    assert len(set(plt.get_fignums()) - before) == 1  # one window, reused
    env.close()
    assert set(plt.get_fignums()) == before


def test_record_video_writes_a_file(tmp_path) -> None:  # noqa: ANN001
    pytest.importorskip("moviepy")
    iio = pytest.importorskip("imageio.v3")
    from gymnasium.wrappers import RecordVideo

    env = gym.make("auvbench/GNRON-v0", render_mode="rgb_array", max_episode_steps=8)
    env = RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
        done = terminated or truncated
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    frames = iio.imread(video)
    assert frames.shape[1:] == (480, 640, 3) and 8 <= len(frames) <= 9


def test_plot_paths_explains_the_episode(utrap: tuple, tmp_path) -> None:  # noqa: ANN001
    task, scene = utrap
    path = np.linspace(scene.start, scene.goal, 50)
    fig = plot_paths(task, scene, {"MPF-VS": path}, tmp_path / "f.png", title="T", subtitle="S")
    assert (tmp_path / "f.png").is_file()
    titles = [ax.get_title() for ax in fig.axes]
    assert "t = 0 s" in titles and f"t = {49 * task.dt:.0f} s" in titles  # the time panels
    legend = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().texts]
    assert "cup's open mouth" in legend and "MPF-VS: ends 0.00 m from the goal" in legend
