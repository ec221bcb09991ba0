"""Render speed: ms per 640 x 480 ``rgb_array`` frame, blitted vs redrawn, per paper task.

    .venv/bin/python benchmarks/render_speed.py [--frames 100]

Steps ``AUVEnv(render_mode="rgb_array")`` with a fixed action and times ``env.render()`` (the
:class:`~auvbench.envs.render.SceneRenderer`: the scene's figure drawn once, then only the
moving parts: vehicle, path, sonar beams, current arrows) against a full ``canvas.draw()`` of the
same figure each frame (what a renderer that redraws does). The first frame, which builds the
figure, is reported apart. Times are CPU ms of this process (``time.process_time``) and wall ms.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import auvbench  # noqa: F401
from auvbench.envs.auv_env import AUVEnv

TASKS = ("GNRON", "UTrap", "Clutter")


def _ms(fn, n: int) -> tuple[float, float]:  # noqa: ANN001
    """Median CPU ms and median wall ms of ``n`` calls of ``fn``."""
    cpu, wall = [], []
    for _ in range(n):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return 1e3 * float(np.median(cpu)), 1e3 * float(np.median(wall))


def measure(task: str, frames: int) -> dict[str, float]:
    """First-frame, blitted and redrawn frame times of ``task`` (paper-exact scene)."""
    env = AUVEnv(task, render_mode="rgb_array", randomize=False)
    env.reset(seed=0)
    t0 = time.perf_counter()
    env.render()
    first = 1e3 * (time.perf_counter() - t0)
    action = np.array([0.3, 0.1], np.float32)

    def blit() -> None:
        env.step(action)
        env.render()

    def redraw() -> None:
        env.step(action)
        env._renderer.fig.canvas.draw()  # the whole figure, as a redrawing renderer would
        env.render()

    blit_cpu, blit_wall = _ms(blit, frames)
    env.reset(seed=0)
    env.render()
    redraw_cpu, redraw_wall = _ms(redraw, max(10, frames // 5))
    env.close()
    return {"first": first, "blit_cpu": blit_cpu, "blit_wall": blit_wall,
            "redraw_cpu": redraw_cpu, "redraw_wall": redraw_wall}  # fmt: skip


def main() -> None:
    """Print one line per task."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100, help="frames timed per task")
    args = parser.parse_args()
    for task in TASKS:
        r = measure(task, args.frames)
        print(f"{task:8s} frame {r['blit_cpu']:5.1f} ms CPU ({r['blit_wall']:5.1f} wall), "
              f"full redraw {r['redraw_cpu']:6.1f} ms CPU ({r['redraw_wall']:6.1f} wall), "
              f"first frame {r['first']:6.0f} ms")  # fmt: skip


if __name__ == "__main__":
    main()
