"""Pictures of a scene (matplotlib): the explanatory trajectory figure and fast episode frames.

Two products, drawn from the same pieces (obstacle faces, the cup's mouth, horizontal sections,
the current on a plane):

- :func:`plot_paths`: one figure that explains an episode or a comparison of planners: a 3D view
  chosen to look into a U-cup's open mouth, a zoom round the goal (where APF stops short of or
  circles the goal, invisible at the scene's scale), and plan views at several times that show
  the time-varying current with each vehicle's position at that time.
- :class:`SceneRenderer`: frames of one scene for ``render()`` and videos. The figure, the
  obstacles and the axes are drawn once; each frame restores that background and draws only the
  vehicle, its path, its sonar beams and the current arrows (blitting), projected with the 3D
  axis's fixed view. About 5-10 ms a frame at 640 x 480 instead of ~150 ms for a full redraw.

Axes: x north, y east, z depth (down). The 3D views invert y as well as z so that the picture
is right-handed (a view from above is a map, north up, east right), like the plan views.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon
from mpl_toolkits.mplot3d import proj3d
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from auvbench.envs.kinematics import body_to_earth
from auvbench.envs.obstacles import Cuboid, Sphere, UShape
from auvbench.envs.tasks import Scene, Task
from auvbench.records import atomic_file

#: Colours of paths by label, so every figure shows a planner in the same colour.
PATH_COLOURS = {"APF": "tab:red", "MPF-VS": "tab:blue", "PPO": "tab:green", "AUV": "tab:blue"}
#: Colour of a U-cup's open mouth.
MOUTH_COLOUR = "darkorange"
#: Metres of arrow per m/s of current.
ARROW_SCALE = 1.5
_OBSTACLE = {"facecolor": "0.55", "edgecolor": "0.25"}


def _colour(label: str, k: int) -> str:
    return PATH_COLOURS.get(label, f"C{(k + 4) % 10}")


# --- geometry of the pictures ------------------------------------------------------------------


def _box_corners(box: Cuboid) -> np.ndarray:
    """The 8 corners of a box, (8, 3); corner ``i`` has signs from the bits of ``i``."""
    h = np.asarray(box.half_extents)
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    return np.asarray(box.center) + (signs * h) @ np.asarray(box.rotation).T


_QUADS = ([0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5])
_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]


def _box_faces(box: Cuboid) -> list[np.ndarray]:
    corners = _box_corners(box)
    return [corners[q] for q in _QUADS]


def cup_mouth(cup: UShape) -> np.ndarray:
    """The rim of a cup's open face (the cavity's mouth), (5, 3), closed (first row repeated)."""
    s = -0.5 * (cup.inner_depth + cup.wall)
    w, h = 0.5 * cup.inner_width, 0.5 * cup.inner_height
    local = np.array([[s, -w, -h], [s, w, -h], [s, w, h], [s, -w, h], [s, -w, -h]])
    return np.asarray(cup.center) + local @ cup.frame.T


def section(obstacle: Sphere | Cuboid | UShape, z: float) -> list[np.ndarray]:
    """The horizontal cut of ``obstacle`` at depth ``z``: polygons of (K, 2) ``(x, y)`` points
    (none where the plane misses it; a cup gives one per wall it cuts)."""
    if isinstance(obstacle, Sphere):
        c, r = np.asarray(obstacle.center), obstacle.radius
        rho2 = r * r - (z - c[2]) ** 2
        if rho2 <= 0.0:
            return []
        a = np.linspace(0.0, 2.0 * np.pi, 48)
        return [c[:2] + np.sqrt(rho2) * np.stack([np.cos(a), np.sin(a)], 1)]
    if isinstance(obstacle, UShape):
        return [p for wall in obstacle.walls for p in section(wall, z)]
    corners = _box_corners(obstacle)
    pts = []
    for a, b in _EDGES:
        za, zb = corners[a, 2], corners[b, 2]
        if (za - z) * (zb - z) <= 0.0 and za != zb:
            pts.append(corners[a, :2] + (z - za) / (zb - za) * (corners[b, :2] - corners[a, :2]))
    if len(pts) < 3:
        return []
    pts = np.asarray(pts)
    mid = pts.mean(0)
    return [pts[np.argsort(np.arctan2(pts[:, 1] - mid[1], pts[:, 0] - mid[0]))]]


def scene_bounds(
    scene: Scene, paths: Sequence[np.ndarray] = (), margin: float = 2.0
) -> tuple[np.ndarray, np.ndarray]:
    """Low and high corners of a box round start, goal, obstacles and ``paths``, m."""
    pts = [np.array([scene.start, scene.goal])]
    pts += [np.asarray(p) for p in paths if len(p)]
    for ob in scene.obstacles:
        c, r = np.asarray(ob.centroid), ob.bounding_radius
        pts.append(np.array([c - r, c + r]))
    allp = np.concatenate(pts)
    return allp.min(0) - margin, allp.max(0) + margin


def view_angles(scene: Scene) -> tuple[float, float]:
    """``(elev, azim)`` of the 3D view, degrees: a scene with a U-cup is seen from in front of
    its mouth, 20 degrees to the side and 10 degrees above its axis, so the cavity shows;
    another scene from the south-west, above."""
    cups = [ob for ob in scene.obstacles if isinstance(ob, UShape)]
    if not cups:
        return 25.0, 235.0
    o = np.asarray(cups[0].opening)
    # matplotlib's azimuth is measured in the axes' displayed frame, whose y axis is inverted.
    elev = float(np.degrees(np.arcsin(np.clip(-o[2], -1.0, 1.0)))) + 10.0
    return elev, float(np.degrees(np.arctan2(-o[1], o[0]))) + 20.0


def _set_3d_axes(ax: Axes, lo: np.ndarray, hi: np.ndarray, scene: Scene) -> None:
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(hi[1], lo[1])  # inverted with z: a right-handed picture
    ax.set_zlim(hi[2], lo[2])  # depth increases downwards
    ax.set_box_aspect(tuple(hi - lo), zoom=1.1)
    ax.set_xlabel("x north (m)")
    ax.set_ylabel("y east (m)")
    ax.set_zlabel("z depth (m)")
    ax.view_init(*view_angles(scene))


def draw_obstacles(ax: Axes, scene: Scene) -> None:
    """Obstacles on a 3D axis: translucent faces with dark edges; a cup's mouth outlined."""
    u, v = np.mgrid[0 : 2 * np.pi : 20j, 0 : np.pi : 12j]
    faces = []
    for ob in scene.obstacles:
        if isinstance(ob, Sphere):
            c, r = np.asarray(ob.center), ob.radius
            ax.plot_surface(
                c[0] + r * np.cos(u) * np.sin(v),
                c[1] + r * np.sin(u) * np.sin(v),
                c[2] + r * np.cos(v),
                color=_OBSTACLE["facecolor"], alpha=0.35, linewidth=0,
            )  # fmt: skip
        else:
            boxes = ob.walls if isinstance(ob, UShape) else (ob,)
            faces += [f for b in boxes for f in _box_faces(b)]
    if faces:
        # shaded by their normals, so a face inside a cup differs from the outside one
        ax.add_collection3d(
            Poly3DCollection(
                faces,
                facecolors=_OBSTACLE["facecolor"],
                edgecolors=_OBSTACLE["edgecolor"],
                alpha=0.45,
                lw=0.5,
                shade=True,
            )
        )
    for k, cup in enumerate(ob for ob in scene.obstacles if isinstance(ob, UShape)):
        m = cup_mouth(cup)
        ax.plot(m[:, 0], m[:, 1], m[:, 2], color=MOUTH_COLOUR, lw=2.2,
                label=None if k else "cup's open mouth")  # fmt: skip


def draw_scene(
    ax: Axes,
    task: Task,
    scene: Scene,
    paths: Mapping[str, np.ndarray],
    t: float = 0.0,
    arrows: bool = True,
) -> None:
    """Draw ``scene`` and ``paths`` (label -> (T, 3) positions) on a 3D axis (depth down).

    :param ax: a ``projection="3d"`` axis.
    :param task: the task (its domain box is not drawn; the view fits the scene and paths).
    :param scene: the episode's scene.
    :param paths: trajectories by label.
    :param t: time at which the current arrows are drawn, s.
    :param arrows: draw the current on the start depth's plane (the current does not vary with
        depth).
    """
    lo, hi = scene_bounds(scene, list(paths.values()))
    draw_obstacles(ax, scene)
    if arrows:
        g, c = _current_grid(scene, lo, hi, scene.start[2], t, 13)
        ax.quiver(g[:, 0], g[:, 1], g[:, 2], c[:, 0], c[:, 1], c[:, 2],
                  color="tab:cyan", alpha=0.8, linewidth=0.8, arrow_length_ratio=0.3,
                  label=f"current at t = {t:.0f} s (every depth)")  # fmt: skip
    for k, (label, p) in enumerate(paths.items()):
        p = np.asarray(p)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=_colour(label, k), lw=1.6, label=label)
    ax.scatter(*scene.start, color="k", marker="o", s=30, label="start")
    ax.scatter(*scene.goal, color="gold", edgecolor="k", marker="*", s=140, label="goal")
    _set_3d_axes(ax, lo, hi, scene)


def _current_grid(
    scene: Scene, lo: np.ndarray, hi: np.ndarray, z: float, t: float, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """An n x n grid on the plane at depth ``z`` and the current there at ``t`` as arrow
    vectors (m of arrow), where the current exceeds 0.05 m/s."""
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
    grid = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], 1)
    cur = scene.current.velocity(grid, t)
    keep = np.linalg.norm(cur, axis=1) > 0.05
    return grid[keep], cur[keep] * ARROW_SCALE


# --- the explanatory figure --------------------------------------------------------------------


def _path_at(p: np.ndarray, t: float, dt: float) -> np.ndarray:
    """Positions up to time ``t`` (the path holds one row per step of ``dt``)."""
    return p[: min(len(p), int(round(t / dt)) + 1)]


def _draw_sections(ax: Axes, scene: Scene, z: float | None = None) -> None:
    """Obstacles on a plan axis (y east horizontal, x north vertical): each obstacle cut at its
    own centre depth (``z=None``) or all at depth ``z``."""
    for ob in scene.obstacles:
        for poly in section(ob, float(ob.centroid[2]) if z is None else z):
            ax.add_patch(Polygon(poly[:, ::-1], closed=True, alpha=0.6, lw=0.6, **_OBSTACLE))
        if isinstance(ob, UShape) and z is None:
            m = cup_mouth(ob)
            ax.plot(m[:, 1], m[:, 0], color=MOUTH_COLOUR, lw=2.0)


def draw_plan(
    ax: Axes,
    scene: Scene,
    paths: Mapping[str, np.ndarray],
    t: float,
    dt: float,
    lo: np.ndarray,
    hi: np.ndarray,
    vmax: float,
) -> object:
    """A plan view at time ``t``: the current's speed (colour) and direction (arrows), the
    obstacles cut at their centre depth, each path up to ``t`` and the vehicle there (a dot).

    :return: the speed image (for a colour bar).
    """
    n = 60
    ys, xs = np.linspace(lo[1], hi[1], n), np.linspace(lo[0], hi[0], n)
    gy, gx = np.meshgrid(ys, xs)
    grid = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], 1)
    speed = np.linalg.norm(scene.current.velocity(grid, t), axis=1).reshape(n, n)
    img = ax.imshow(speed, origin="lower", extent=(lo[1], hi[1], lo[0], hi[0]), cmap="Blues",
                    vmin=0.0, vmax=vmax, aspect="equal", interpolation="bilinear")  # fmt: skip
    g, c = _current_grid(scene, lo, hi, 0.0, t, 21)
    ax.quiver(g[:, 1], g[:, 0], c[:, 1], c[:, 0], color="k", alpha=0.6, width=0.008,
              angles="xy", scale_units="xy", scale=1.0)  # fmt: skip
    _draw_sections(ax, scene)
    for k, (label, p) in enumerate(paths.items()):
        q = _path_at(np.asarray(p), t, dt)
        ax.plot(q[:, 1], q[:, 0], color=_colour(label, k), lw=1.4)
        ax.plot(q[-1, 1], q[-1, 0], "o", color=_colour(label, k), ms=5, mec="k", mew=0.6)
    ax.plot(scene.start[1], scene.start[0], "ko", ms=4)
    ax.plot(scene.goal[1], scene.goal[0], "*", color="gold", mec="k", ms=11)
    ax.set_xlim(lo[1], hi[1])
    ax.set_ylim(lo[0], hi[0])
    ax.set_title(f"t = {t:.0f} s", fontsize=10)
    ax.tick_params(labelsize=8)
    return img


def zoom_half_width(
    goal: np.ndarray, paths: Mapping[str, np.ndarray], dt: float, tolerance: float
) -> float:
    """Half width of the zoom round the goal, m: 1 m, or up to 4 m to hold the last 20 s of
    every path that ends short of the goal but within 3 m of it (e.g. APF circling it)."""
    far = [0.0]
    for p in paths.values():
        d = np.linalg.norm(np.asarray(p) - goal, axis=1)
        if len(d) and tolerance < d[-1] < 3.0:
            far.append(float(d[-int(round(20.0 / dt)) - 1 :].max()))
    return float(np.clip(1.15 * max(far), 1.0, 4.0))


def draw_goal_zoom(
    ax: Axes, scene: Scene, paths: Mapping[str, np.ndarray], tolerance: float, half: float = 1.0
) -> None:
    """Plan view of the square of half width ``half`` (m) round the goal: obstacles cut at
    their centre depth, the goal tolerance, every path and where it ended (its 3D distance to
    the goal in the legend)."""
    goal = np.asarray(scene.goal)
    _draw_sections(ax, scene)
    ax.add_patch(Circle((goal[1], goal[0]), tolerance, fill=False, ec="k", lw=0.8))
    for k, (label, p) in enumerate(paths.items()):
        p = np.asarray(p)
        d = float(np.linalg.norm(p[-1] - goal))
        ax.plot(p[:, 1], p[:, 0], color=_colour(label, k), lw=1.4)
        ax.plot(p[-1, 1], p[-1, 0], "X", color=_colour(label, k), ms=9, mec="k", mew=0.6,
                label=f"{label}: ends {d:.2f} m from the goal")  # fmt: skip
    ax.plot(goal[1], goal[0], "*", color="gold", mec="k", ms=16, zorder=5)
    ax.set_xlim(goal[1] - half, goal[1] + half)
    ax.set_ylim(goal[0] - half, goal[0] + half)
    ax.set_aspect("equal")
    ax.set_title(f"Zoom round the goal, from above ({2 * half:.1f} m square)", fontsize=10)
    ax.set_xlabel("y east (m)", fontsize=9)
    ax.set_ylabel("x north (m)", fontsize=9)
    ax.tick_params(labelsize=8)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=9, frameon=False)


def plot_paths(
    task: Task,
    scene: Scene,
    paths: Mapping[str, np.ndarray],
    out: str | Path | None = None,
    title: str | None = None,
    t: float = 0.0,
    subtitle: str | None = None,
    n_times: int = 4,
) -> Figure:
    """The figure of ``paths`` (label -> (T, 3) positions, one row per step of ``task.dt``) in
    ``scene``: a 3D view (the current at ``t`` on the start plane), a zoom round the goal, and
    ``n_times`` plan views of the current at times spread over the longest path with each
    vehicle's position at that time. Saved atomically to ``out`` if given.

    :param title: first line of the title (default: the task id).
    :param subtitle: a smaller second line (e.g. what the conditions were).
    :param n_times: plan views (at least 2).
    """
    fig = Figure(figsize=(11.0, 9.2), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    head = title or task.id
    fig.suptitle(head if subtitle is None else f"{head}\n{subtitle}", fontsize=12)
    top, bottom = fig.subfigures(2, 1, height_ratios=(1.6, 1.0))
    grid = top.add_gridspec(1, 2, width_ratios=(2.0, 1.0))
    ax3 = top.add_subplot(grid[0, 0], projection="3d")
    draw_scene(ax3, task, scene, paths, t=t)
    ax3.legend(loc="upper left", fontsize=9, framealpha=0.85)
    ax3.set_title("3D view", fontsize=10)
    zoom = top.add_subplot(grid[0, 1])
    goal = np.asarray(scene.goal)
    half = zoom_half_width(goal, paths, task.dt, task.goal_tolerance)
    draw_goal_zoom(zoom, scene, paths, task.goal_tolerance, half)
    lo, hi = scene_bounds(scene, list(paths.values()), margin=1.0)
    longest = max([len(p) for p in paths.values()] + [1]) - 1
    vmax = float(getattr(scene.current, "peak_speed", 1.0))
    axes = bottom.subplots(1, n_times, sharey=True)
    times = np.linspace(0.0, longest * task.dt, n_times)
    for k, (ax, tk) in enumerate(zip(axes, times, strict=True)):
        img = draw_plan(ax, scene, paths, float(tk), task.dt, lo, hi, vmax)
        ax.set_xlabel("y east (m)", fontsize=9)
        if k == 0:
            ax.set_ylabel("x north (m)", fontsize=9)
    bar = bottom.colorbar(img, ax=axes, shrink=0.9, pad=0.01)
    bar.set_label("current speed (m/s)", fontsize=9)
    bottom.suptitle(
        "From above at four times: the current (the same at every depth; arrows: direction), "
        "obstacles cut at their centre depth, dots: each vehicle then", fontsize=10,
    )  # fmt: skip
    if out is not None:
        with atomic_file(Path(out)) as tmp:
            fig.savefig(tmp, dpi=100)
    return fig


# --- fast frames -------------------------------------------------------------------------------


class SceneRenderer:
    """Frames of one scene: the vehicle (a dot and its heading), the path so far, the sonar
    beams that see an echo (lines to the hit points) and the current on the vehicle's depth
    plane at the frame's time.

    The figure and everything that does not move are drawn once (:meth:`_background`); a frame
    restores that picture and draws the moving artists on it, projected with the axis's fixed
    view (so they are drawn over the obstacles, never hidden by them).

    :param task: the task (its sonar and ``dt``).
    :param scene: the scene.
    :param size: frame size in pixels, (width, height).
    :param window: draw in a pyplot window (``render_mode="human"``) instead of off-screen.
    :param title: the title above the view (default: the task id).
    """

    def __init__(
        self,
        task: Task,
        scene: Scene,
        size: tuple[int, int] = (640, 480),
        window: bool = False,
        title: str | None = None,
    ) -> None:
        self.task, self.scene, self.window = task, scene, window
        dpi = 80
        figsize = (size[0] / dpi, size[1] / dpi)
        if window:
            import matplotlib.pyplot as plt

            self.fig = plt.figure(figsize=figsize, dpi=dpi)
        else:
            self.fig = Figure(figsize=figsize, dpi=dpi)
            FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_subplot(projection="3d")
        self.fig.subplots_adjust(0.02, 0.06, 0.96, 0.94)
        self.lo, self.hi = scene_bounds(scene)
        draw_obstacles(self.ax, scene)
        self.ax.scatter(*scene.start, color="k", marker="o", s=20)
        self.ax.scatter(*scene.goal, color="gold", edgecolor="k", marker="*", s=90)
        _set_3d_axes(self.ax, self.lo, self.hi, scene)
        self.ax.tick_params(labelsize=7)
        for axis in (self.ax.xaxis, self.ax.yaxis, self.ax.zaxis):
            axis.label.set_size(8)
        self.ax.set_title(title or task.id, fontsize=9)
        # moving artists: plain 2D artists in the axis's projected coordinates
        self._current = LineCollection([], colors="tab:cyan", linewidths=0.9, alpha=0.9)
        self._beams = LineCollection([], colors="tab:orange", linewidths=0.5, alpha=0.6)
        self._path = Line2D([], [], color="tab:blue", lw=1.5)
        self._heading = Line2D([], [], color="k", lw=2.0)
        self._vehicle = Line2D([], [], marker="o", ms=6, color="tab:blue", mec="k", ls="")
        self._hits = Line2D([], [], marker=".", ms=3, color="tab:red", ls="")
        self._text = self.ax.text2D(0.02, 0.95, "", transform=self.ax.transAxes, fontsize=8)
        self._artists = (self._current, self._beams, self._path, self._heading, self._vehicle,
                         self._hits, self._text)  # fmt: skip
        for a in self._artists[:-1]:  # not added to the axis, which would project them as 3D
            a.set_figure(self.fig)
            a.set_transform(self.ax.transData)
            a.set_clip_box(self.ax.bbox)
        for a in self._artists:
            a.set_animated(True)
        self._bg = None
        self._shown_at: float | None = None

    def _background(self) -> None:
        """Draw the still picture once and keep its pixels."""
        canvas = self.fig.canvas
        canvas.draw()
        self._bg = canvas.copy_from_bbox(self.fig.bbox)

    def _project(self, pts: np.ndarray) -> np.ndarray:
        x, y, _ = proj3d.proj_transform(pts[..., 0], pts[..., 1], pts[..., 2], self.ax.M)
        return np.stack([x, y], -1)

    def _segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return self._project(np.stack([a, b], 1).reshape(-1, 3)).reshape(-1, 2, 2)

    def update(self, path: np.ndarray, attitude: np.ndarray, t: float) -> None:
        """Draw the frame of a vehicle that has flown ``path`` ((K, 3), now at ``path[-1]``)
        with attitude ``[theta, psi]`` at time ``t``."""
        if self._bg is None:
            self._background()
        path = np.asarray(path, dtype=float).reshape(-1, 3)
        pos = path[-1]
        rot = body_to_earth(np.array([attitude[0]], float), np.array([attitude[1]], float))
        sonar = self.task.sonar
        ranges = sonar.cast(self.scene.packed, pos[None], rot)[0]
        hits = sonar.hit_points(pos, rot[0], ranges)
        g, c = _current_grid(self.scene, self.lo, self.hi, float(pos[2]), t, 9)
        self._current.set_segments(self._segments(g, g + c))
        self._beams.set_segments(self._segments(np.broadcast_to(pos, hits.shape), hits))
        xy = self._project(path)
        self._path.set_data(xy[:, 0], xy[:, 1])
        nose = self._project(np.array([pos, pos + 1.5 * rot[0][:, 0]]))
        self._heading.set_data(nose[:, 0], nose[:, 1])
        self._vehicle.set_data(xy[-1:, 0], xy[-1:, 1])
        h = self._project(hits) if len(hits) else np.zeros((0, 2))
        self._hits.set_data(h[:, 0], h[:, 1])
        self._text.set_text(f"t = {t:5.1f} s   sonar echoes: {len(hits)}")
        canvas = self.fig.canvas
        canvas.restore_region(self._bg)
        renderer = canvas.get_renderer()
        for a in self._artists:
            a.draw(renderer)

    def frame(self, path: np.ndarray, attitude: np.ndarray, t: float) -> np.ndarray:
        """The frame (see :meth:`update`) as an (H, W, 3) uint8 image."""
        self.update(path, attitude, t)
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def show(self, path: np.ndarray, attitude: np.ndarray, t: float, fps: float) -> None:
        """Draw the frame in the window and wait so that frames come ``fps`` a second."""
        self.update(path, attitude, t)
        canvas = self.fig.canvas
        if self._shown_at is None:
            with warnings.catch_warnings():  # a non-interactive backend (Agg) cannot show
                warnings.simplefilter("ignore", UserWarning)
                self.fig.show()
        canvas.blit(self.fig.bbox)
        canvas.flush_events()
        now = time.perf_counter()
        if self._shown_at is not None:
            time.sleep(max(0.0, 1.0 / fps - (now - self._shown_at)))
        self._shown_at = time.perf_counter()

    def close(self) -> None:
        """Release the figure (and close its window)."""
        if self.window:
            import matplotlib.pyplot as plt

            plt.close(self.fig)


def render_rgb(task: Task, scene: Scene, paths: Mapping[str, np.ndarray], t: float) -> np.ndarray:
    """One full-size static picture of ``scene`` and ``paths`` as an (H, W, 3) uint8 image."""
    fig = plot_paths(task, scene, paths, t=t)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
