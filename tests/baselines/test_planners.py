"""Planner registry, parameters, seeding, determinism, perception modes and success rates."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import auvbench  # noqa: F401
from auvbench.baselines import APF, MPF, PAPER_PARAMS, FieldParams, Planner
from auvbench.baselines.steering import steering_action
from auvbench.envs import AUVVectorEnv, Sonar
from auvbench.envs.kinematics import body_to_earth
from auvbench.envs.rollout import rollout
from auvbench.envs.tasks import EVAL_SEEDS, make_task
from auvbench.envs.truth import VehicleTruth
from auvbench.experiments.evaluate import evaluate
from auvbench.experiments.registry import PLANNERS, make_planner
from auvbench.jit import use_backend

SCRIPTED = ("apf", "apf-vs", "mpf-vs", "mpf-no-m", "mpf-no-rotation", "mpf-no-vs", "mpf-paper-b")


def run(planner: Planner, env_id: str, seed: int, **env_kw) -> tuple[dict, np.ndarray]:
    (ep,) = rollout(planner, gym.make(env_id, **env_kw), [seed])
    return ep.info, ep.positions


def test_registry_names_and_flags() -> None:
    assert set(SCRIPTED) | {"goal-seeker", "blind-detour", "reference", "ppo"} == set(PLANNERS)
    flags = {
        "apf": ("apf", False, False, True),
        "apf-vs": ("apf", False, False, True),
        "mpf-vs": ("mpf", True, True, True),
        "mpf-no-m": ("mpf", True, False, True),
        "mpf-no-rotation": ("mpf", False, True, True),
        "mpf-no-vs": ("mpf", True, True, False),
        "mpf-paper-b": ("mpf", True, True, True),
    }
    for name, (model, rotation, m, vs) in flags.items():
        p = make_planner(name)
        assert p.name == name and p.model == model and p.paper_b == (name == "mpf-paper-b")
        assert (p.rotation, p.distance_factor) == (rotation, m or model == "apf")
        assert p.velocity_synthesis == (vs if model == "mpf" else name == "apf-vs")
    with pytest.raises(KeyError, match="known: apf"):
        make_planner("mpf")
    with pytest.raises(TypeError, match="unknown planner parameter"):
        make_planner("mpf-vs", lambda1=2.0)
    with pytest.raises(TypeError, match="fixed by the planner's name"):
        make_planner("mpf-no-m", distance_factor=True)
    with pytest.raises(ValueError, match="obstacles"):
        make_planner("apf", obstacles="lidar")
    with pytest.raises(ValueError, match="l1"):
        make_planner("apf", l1=-1.0)


def test_lazy_entries_import_only_when_built() -> None:
    code = (
        "import sys, auvbench.experiments.registry as r; "
        "print(sorted(m for m in ('auvbench.baselines.reference', 'auvbench.agents.planner') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    from auvbench.baselines.reference import ReferencePlanner

    assert isinstance(make_planner("reference"), ReferencePlanner)
    with pytest.raises(TypeError):
        make_planner("ppo")  # needs model=


def test_paper_parameters_per_task_and_overrides() -> None:
    p = make_planner("apf")
    p.reset(make_task("UTrap"), seed=0)
    assert (p.params.l1, p.params.l2, p.params.d_o) == (0.01, 5.0, 5.0)
    p = make_planner("mpf-vs", l1=2.5)
    p.reset(make_task("Clutter"), seed=0)
    assert (p.params.l1, p.params.l2, p.params.a, p.params.d_o) == (2.5, 2.8, 1.5, 6.0)
    p.reset(make_task("Random"), seed=0)
    assert p.params.d_o is None and p.params == FieldParams(l1=2.5, d_o=None)
    assert PAPER_PARAMS["mpf"]["UTrap"]["R"] == 1.0


def test_theta_comes_from_the_planner_generator() -> None:
    task = make_task("UTrap", randomize=False)
    thetas = []
    for seed in range(40):
        p = MPF()
        p.reset(task, seed=seed)
        q = MPF()
        q.reset(task, seed=seed)
        assert p.theta == q.theta
        lo, hi = p.params.theta_min, p.params.theta_max
        assert lo <= abs(p.theta) <= hi
        thetas.append(p.theta)
    assert min(thetas) < 0 < max(thetas) and len(set(thetas)) == 40


@pytest.mark.parametrize("max_rate", [None, 1.0])
def test_same_seed_gives_an_identical_trajectory(max_rate: float | None) -> None:
    a, pa = run(make_planner("mpf-vs"), "auvbench/UTrap-v0", 1_000_003, max_rate=max_rate)
    b, pb = run(make_planner("mpf-vs"), "auvbench/UTrap-v0", 1_000_003, max_rate=max_rate)
    assert np.array_equal(pa, pb) and a["time"] == b["time"]
    c, pc = run(make_planner("mpf-vs"), "auvbench/UTrap-v0", 1_000_004, max_rate=max_rate)
    assert not (len(pc) == len(pa) and np.array_equal(pc, pa))


@pytest.mark.parametrize("task", ["GNRON", "UTrap", "Clutter", "Random"])
def test_sonar_mode_runs_on_every_task(task: str) -> None:
    planner = make_planner("mpf-vs", obstacles="sonar")
    info, _ = run(planner, f"auvbench/{task}-v0", EVAL_SEEDS[0])
    assert np.isfinite(planner.slot_planner(0).last["attenuation"])
    # seeing only its present scan it still reaches the goal of this scene (Random's included)
    assert info["success"] and not info["collision"]


def test_sonar_mode_sees_only_the_present_scan() -> None:
    env = gym.make("auvbench/UTrap-v0", randomize=False)
    obs, info = env.reset(seed=0)
    state = info["state"].copy()
    state[:3] = (7.5, 7.5, 5.6)  # 2 m in front of the cup's mouth, facing it
    task, scene = env.unwrapped.task, env.unwrapped.scene
    empty = np.full(task.sonar.shape, task.sonar.max_range)  # every beam at max range: no hit
    for mode, trap_seen in (
        ("map", True),  # map mode ignores the scan
        ("sonar", False),  # an empty scan: nothing there
    ):
        p = make_planner("mpf-vs", obstacles=mode)
        p.reset(task, seed=0, scene=scene)
        truth = VehicleTruth(task, state, info["current"], 0.0, empty, scene, 0)
        p.act(obs, truth)
        assert (p.last["attenuation"] > 0.5) is trap_seen, mode


@pytest.mark.expensive
@pytest.mark.parametrize("max_rate", [None, 1.0])
@pytest.mark.parametrize("task", ["GNRON", "UTrap", "Clutter"])
def test_mpf_vs_success_rate_on_randomised_episodes(task: str, max_rate: float | None) -> None:
    # A fixed subset of the evaluation seeds; the 100-episode figures (all of EVAL_SEEDS) are
    # in docs/paper-notes.md (benchmarks/planner_speed.py --episodes 100).
    # All 50 in one batch: a vector env's slot plays the single env's episode of its seed
    # (tests/envs/test_vector_env.py), so the rows are those of 50 single-env runs.
    seeds = EVAL_SEEDS[:50]
    rows = evaluate(make_planner("mpf-vs"), task, seeds, num_envs=len(seeds), max_rate=max_rate)
    assert [r["seed"] for r in rows] == list(seeds)
    wins = sum(bool(r["success"]) and not r["collision"] for r in rows)
    assert wins >= math.ceil(0.95 * len(seeds))


def test_apf_and_mpf_are_planners() -> None:
    assert isinstance(APF(), Planner) and isinstance(MPF(), Planner)
    with pytest.raises(ValueError, match="truth=env.unwrapped.truth"):
        p = MPF()
        p.reset(make_task("GNRON"), seed=0)
        p.predict({})
    with pytest.raises(ValueError, match="reset"):
        MPF().act({}, None)  # type: ignore[arg-type]


def _reference(name: str, **kw) -> Planner:
    """The per-slot reference path: copies of the single-vehicle planner calling act()."""
    planner = make_planner(name, **kw)
    planner.vectorised = False
    return planner


@pytest.mark.expensive
@pytest.mark.parametrize("name", SCRIPTED)
def test_vectorised_predict_equals_the_per_slot_reference(name: str) -> None:
    # The compiled loop over the slots (PotentialFieldPlanner.predict) against Planner.predict's
    # copies calling act(): the same episodes, records and last step, bit for bit; 3 vehicles
    # over 5 seeds, so slots start again mid-rollout (and two idle at the end).
    cases = [("GNRON", {}), ("UTrap", {}), ("Clutter", {}), ("Random", {}),
             ("UTrap", {"max_rate": None})]  # fmt: skip
    if name in ("apf", "mpf-vs"):
        cases += [("UTrap", {"obstacles": "sonar"}), ("Random", {"obstacles": "sonar"})]
    for task, kw in cases:
        mode = {"obstacles": kw.pop("obstacles")} if "obstacles" in kw else {}
        fast, ref = make_planner(name, **mode), _reference(name, **mode)
        a = rollout(fast, task, EVAL_SEEDS[:5], num_envs=3, max_steps=300, **kw)
        b = rollout(ref, task, EVAL_SEEDS[:5], num_envs=3, max_steps=300, **kw)
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x.positions, y.positions), (task, kw, mode, x.seed)
            assert np.array_equal(x.attitudes, y.attitudes) and x.record == y.record
        for i in range(3):  # an idle slot that ended was not started again: None in both
            p, q = fast.slot_planner(i), ref.slot_planner(i)
            assert (p is None) == (q is None), (task, kw, mode, i)
            if p is not None:
                assert p.last == q.last and p.theta == q.theta and p.record() == q.record()


def test_slot_planner_edits_carry_into_the_batch() -> None:
    # slot_planner(i) is the slot's planner with its present state; what a caller does with it
    # (here: one extra act() on slot 1 and a new B on slot 2) carries into the next step.
    venv = AUVVectorEnv("UTrap", 3, autoreset_mode=AutoresetMode.DISABLED)
    obs, _ = venv.reset(seed=list(EVAL_SEEDS[:3]))
    fast, ref = make_planner("mpf-vs"), _reference("mpf-vs")
    starts = np.ones(3, dtype=bool)
    for k in range(80):
        truth = venv.truth()
        a, _ = fast.predict(obs, None, starts, truth=truth)
        b, _ = ref.predict(obs, None, starts, truth=truth)
        assert np.array_equal(a, b), k
        if k == 40:
            for planner in (fast, ref):
                planner.slot_planner(1).act({key: v[1] for key, v in obs.items()}, truth.slot(1))
                planner.slot_planner(2).attenuation = 0.75
        for i in range(3):
            assert fast.slot_planner(i).last == ref.slot_planner(i).last
        obs, _, terminated, truncated, _ = venv.step(a)
        assert not (terminated | truncated).any()
        starts[:] = False
    assert fast.episode_record(1) == ref.episode_record(1)
    assert fast.slot_planner(3) is None and fast.episode_record(5) == {}


@pytest.mark.parametrize(("name", "obstacles"), [("mpf-vs", "map"), ("apf-vs", "sonar")])
def test_the_planner_step_is_the_same_compiled_and_interpreted(name: str, obstacles: str) -> None:
    # The numpy backend runs plan_slots and the kernels it calls as the present source. numba's
    # cache of plan_slots does not notice edits of the kernels in the package's other files, so
    # this test also fails on a stale cache. The same actions and records, bit for bit, with the
    # MPF's rotation acting.
    venv = AUVVectorEnv("UTrap", 3, autoreset_mode=AutoresetMode.DISABLED)
    obs, _ = venv.reset(seed=list(EVAL_SEEDS[:3]))
    compiled, interpreted = (make_planner(name, obstacles=obstacles) for _ in range(2))
    starts, turned = np.ones(3, dtype=bool), 0
    for k in range(120):
        truth = venv.truth()
        a, _ = compiled.predict(obs, None, starts, truth=truth)
        with use_backend("numpy"):
            b, _ = interpreted.predict(obs, None, starts, truth=truth)
        assert np.array_equal(a, b), k
        for i in range(3):
            last = compiled.slot_planner(i).last
            assert last == interpreted.slot_planner(i).last, (k, i)
            turned += last["rotation"] != 0.0
        obs, _, terminated, truncated, _ = venv.step(a)
        if (terminated | truncated).any():
            break
        starts[:] = False
    assert k > 50 and (turned > 0 or name == "apf-vs")


@pytest.mark.parametrize("vectorised", [True, False])
def test_inactive_slots_are_skipped_and_started_when_active_again(vectorised: bool) -> None:
    # Truth.active: a planner returns zeros for an inactive slot and leaves its state alone; a
    # slot whose episode starts while it is inactive is started at its next active call. The
    # active slots act, bit for bit, as with every slot active (the slots are independent).
    venv = AUVVectorEnv("UTrap", 3, autoreset_mode=AutoresetMode.DISABLED)
    obs, _ = venv.reset(seed=list(EVAL_SEEDS[:3]))
    masked, full = make_planner("mpf-vs"), make_planner("mpf-vs")
    masked.vectorised = full.vectorised = vectorised
    starts = np.ones(3, dtype=bool)
    active = np.array([True, False, True])
    for k in range(30):
        truth = venv.truth()
        a, _ = masked.predict(obs, None, starts, truth=replace(truth, active=active))
        b, _ = full.predict(obs, None, starts, truth=truth)
        assert np.array_equal(a[active], b[active]) and not a[~active].any(), k
        if k == 0:
            assert masked.slot_planner(1) is None  # never started
        obs, *_ = venv.step(b)
        starts[:] = False
    # slot 0 is inactive when its next episode starts; its next active call starts it afresh
    obs, _ = venv.reset(seed=list(EVAL_SEEDS[3:6]))
    truth = venv.truth()
    idle = np.array([False, True, True])
    masked.predict(obs, None, np.ones(3, dtype=bool), truth=replace(truth, active=idle))
    assert masked.slot_planner(0) is None
    a, _ = masked.predict(obs, None, np.zeros(3, dtype=bool), truth=truth)
    fresh, _ = make_planner("mpf-vs").predict(obs, None, np.ones(3, dtype=bool), truth=truth)
    assert np.array_equal(a[0], fresh[0])
    assert masked.slot_planner(0).scene is truth.scenes[0]  # started on the new scene


def test_one_vehicle_observation_gives_one_action() -> None:
    env = gym.make("auvbench/Clutter-v0")
    obs, _ = env.reset(seed=EVAL_SEEDS[2])
    truth = env.unwrapped.truth()
    fast, ref = make_planner("mpf-vs"), _reference("mpf-vs")
    a, state = fast.predict(obs, truth=truth)
    assert a.shape == (2,) and a.dtype == np.float32 and state is None
    assert np.array_equal(a, ref.predict(obs, truth=truth)[0])
    batched = {k: np.stack([v, v]) for k, v in obs.items()}
    with pytest.raises(ValueError, match="rows"):
        fast.predict(batched, truth=truth)


def test_steering_action_is_rowwise() -> None:
    # N rows at once (and per-row limits) give what each row gives alone, bit for bit.
    rng = np.random.default_rng(7)
    state = rng.normal(size=(40, 5)) * [10, 10, 10, 0.5, 4]
    direction = rng.normal(size=(40, 3))
    direction[::4, 2] = 0.0
    change, pitch = rng.uniform(0.05, 0.2, 40), rng.uniform(0.5, 1.2, 40)
    rows = steering_action(state, direction, change, pitch)
    assert rows.shape == (40, 2) and np.all(np.abs(rows) <= 1.0)
    for i in range(40):
        one = steering_action(state[i], direction[i], float(change[i]), float(pitch[i]))
        assert np.array_equal(one[0], rows[i])
    shared = steering_action(state, direction, 0.1, 1.0)
    assert np.array_equal(shared, steering_action(state, direction, np.full(40, 0.1), 1.0))


def test_sonar_mode_reads_the_measured_ranges() -> None:
    # a blanked sonar: the exact ranges show the cup, the measured ones nothing
    env = gym.make("auvbench/UTrap-v0", randomize=False, sonar=Sonar(blank=True))
    obs, info = env.reset(seed=0)
    state = info["state"].copy()
    state[:3] = (7.5, 7.5, 5.6)  # 2 m in front of the cup's mouth, facing it
    task, scene = env.unwrapped.task, env.unwrapped.scene
    exact = task.sonar.cast(scene.packed, state[None, :3], body_to_earth(state[3:4], state[4:5]))[0]
    assert exact.min() < 3.0
    for measured, trap_seen in ((None, True), (np.full(task.sonar.shape, 10.0), False)):
        p = make_planner("mpf-vs", obstacles="sonar")
        p.reset(task, seed=0, scene=scene)
        p.act(obs, VehicleTruth(task, state, info["current"], 0.0, exact, scene, 0, measured))
        assert (p.last["attenuation"] > 0.5) is trap_seen
