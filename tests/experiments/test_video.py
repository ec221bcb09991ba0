"""``auvbench video``: a playable file with the stated number of frames."""

from __future__ import annotations

import pytest

from auvbench.experiments.cli import main
from auvbench.experiments.cli.video import frame_steps

iio = pytest.importorskip("imageio.v3")
pytest.importorskip("imageio_ffmpeg")


def test_frame_steps_take_every_kth_and_the_last() -> None:
    assert frame_steps(10, 1) == list(range(11))
    assert frame_steps(12, 5) == [0, 5, 10, 12]
    assert frame_steps(10, 5) == [0, 5, 10]
    assert frame_steps(0, 3) == [0]


@pytest.mark.parametrize(("suffix", "every", "frames"), [(".mp4", 5, 4), (".gif", 4, 4)])
def test_video_writes_the_stated_frames(tmp_path, capsys, suffix, every, frames) -> None:  # noqa: ANN001
    out = tmp_path / f"ep{suffix}"
    args = ["video", "--task", "UTrap", "--planner", "mpf-vs", "--max-steps", "12",
            "--every", str(every), "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    line = capsys.readouterr().out
    assert f"({frames} frames at " in line and "12 steps" in line
    video = iio.imread(out)
    assert video.shape[0] == frames and video.shape[1:3] == (480, 640)
    assert not (video[0] == video[-1]).all()  # the vehicle moved
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left


def test_video_rejects_an_unknown_format_before_running(tmp_path, capsys) -> None:  # noqa: ANN001
    assert main(["video", "--out", str(tmp_path / "ep.avi")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and ".mp4 or .gif" in err
    assert list(tmp_path.iterdir()) == []
