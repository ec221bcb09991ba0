"""``auvbench video``: a video (mp4 or gif) of one planner episode.

    auvbench video --task UTrap --planner mpf-vs --point-mass --out utrap.mp4

runs the episode as ``auvbench plan`` does (the same options: paper-exact scene unless
``--randomize``, ``--point-mass``, ``--obstacles``, ``--model`` for PPO), then draws one frame
per ``--every`` steps (and the last step) with :class:`auvbench.envs.render.SceneRenderer`: the
3D scene, the path so far, the vehicle and its heading, the sonar beams that see an echo and
the current on the vehicle's depth plane at that time. Prints the file, its frame count and
frame rate. Needs the ``video`` extra (``pip install auvbench[video]``: imageio with its ffmpeg
plugin); an mp4 is streamed to disk, a gif is kept in memory until it is written (use
``--every`` for long episodes).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.experiments.cli.common import (
    CliError,
    add_episode_arguments,
    check_task,
    episode_env_overrides,
    episode_planner,
    positive_int,
)

#: Video formats by file suffix.
VIDEO_SUFFIXES = (".mp4", ".gif")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``video`` subcommand to an ``argparse`` subparsers object.

    :param subparsers: what ``ArgumentParser.add_subparsers()`` returned.
    :return: the new subparser.
    """
    video = subparsers.add_parser("video", help="write an mp4 or gif of one planner episode")
    video.add_argument("--task", default="GNRON", help="task name (GNRON, UTrap, Clutter, Random)")
    add_episode_arguments(video)
    video.add_argument("--out", default="episode.mp4", help="video file (.mp4 or .gif)")
    video.add_argument("--fps", type=positive_int, default=None,
                       help="frames per second (default: real time, 1 / (dt * every))")  # fmt: skip
    video.add_argument("--every", type=positive_int, default=1, help="one frame per N steps")
    video.add_argument("--max-steps", type=positive_int, default=None,
                       help="cut the episode after this many steps (default: its end)")  # fmt: skip
    video.set_defaults(func=run)
    return video


def frame_steps(steps: int, every: int) -> list[int]:
    """The steps drawn: 0, every, 2 every, ... and always the last one (``steps``)."""
    out = list(range(0, steps + 1, every))
    return out if out[-1] == steps else [*out, steps]


def _writer(path: Path, fps: float) -> Any:
    """An imageio writer of ``path`` (its suffix picks the format), or a :class:`CliError` when
    the video extra is not installed."""
    try:
        import imageio.v2 as imageio

        if path.suffix.lower() == ".mp4":
            import imageio_ffmpeg  # noqa: F401  (the mp4 writer's ffmpeg binary)

            return imageio.get_writer(path, format="FFMPEG", fps=fps, codec="libx264",
                                      macro_block_size=16, ffmpeg_log_level="error")  # fmt: skip
        return imageio.get_writer(path, mode="I", duration=1000.0 / fps, loop=0)
    except ImportError:
        raise CliError(
            "auvbench video needs imageio and imageio-ffmpeg: pip install 'auvbench[video]'"
        ) from None


def _frames(task: Any, episode: Any, steps: list[int], title: str) -> Iterator[np.ndarray]:
    from auvbench.envs.render import SceneRenderer

    renderer = SceneRenderer(task, episode.scene, title=title)
    try:
        for k in steps:
            yield renderer.frame(episode.positions[: k + 1], episode.attitudes[k],
                                 float(episode.times[k]))  # fmt: skip
    finally:
        renderer.close()


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run the episode that ``args`` describe and write its video; print one line.

    :raises CliError: an unknown task, planner or perception mode, an unsupported ``--out``
        suffix, or the video extra missing.
    :return: the file, frame count, frame rate and the episode's outcome.
    """
    import gymnasium as gym
    from tqdm import tqdm

    from auvbench.envs.rollout import rollout
    from auvbench.experiments.runs import check_output_dir
    from auvbench.records import atomic_file

    task_name = check_task(args.task)
    out = Path(args.out)  # checked before the episode runs
    if out.is_dir() or out.suffix.lower() not in VIDEO_SUFFIXES:
        raise CliError(f"--out {out}: give a {' or '.join(VIDEO_SUFFIXES)} file name")
    check_output_dir(out.parent, "the folder of --out")
    planner_name, planner = episode_planner(args)
    env = gym.make(f"auvbench/{task_name}-v0", **episode_env_overrides(args))
    task = env.unwrapped.task
    (ep,) = rollout(planner, env, [args.seed], max_steps=args.max_steps)
    env.close()
    info = ep.info
    outcome = "success" if info["success"] else "collision" if info["collision"] else "timeout"
    steps = frame_steps(ep.steps, args.every)
    fps = args.fps or max(1, round(1.0 / (task.dt * args.every)))
    title = f"{task.id}: {planner_name}, {outcome} at t = {info['time']:.1f} s"
    with atomic_file(out) as tmp:
        writer = _writer(tmp, fps)
        try:
            frames = tqdm(_frames(task, ep, steps, title), total=len(steps), unit="frame",
                          desc=f"{out.name}", file=sys.stderr, disable=None)  # fmt: skip
            for frame in frames:  # a bar on a terminal (disable=None: none when piped)
                writer.append_data(frame)
        finally:
            writer.close()
    summary = {"out": str(out), "frames": len(steps), "fps": fps, "outcome": outcome}
    print(f"{title}: wrote {out} ({len(steps)} frames at {fps} fps, {ep.steps} steps)")
    return summary
