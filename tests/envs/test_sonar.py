"""Oracles for the forward-looking sonar."""

import math

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import auvbench  # noqa: F401
from auvbench.envs import AUVEnv, AUVVectorEnv, NoCurrent, Task
from auvbench.envs.kinematics import body_to_earth
from auvbench.envs.obstacles import Sphere, pack
from auvbench.envs.sonar import Sonar
from auvbench.envs.truth import VehicleTruth


def test_default_layout_is_240_beams_covering_the_field_of_view() -> None:
    sonar = Sonar()
    assert sonar.n_beams == 240 and sonar.shape == (10, 24)
    d = sonar.body_directions
    assert d.shape == (240, 3) and np.allclose(np.linalg.norm(d, axis=1), 1.0)
    az = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    el = np.degrees(np.arcsin(-d[:, 2]))
    assert az.min() == pytest.approx(-60.0) and az.max() == pytest.approx(60.0)
    assert el.min() == pytest.approx(-15.0) and el.max() == pytest.approx(15.0)
    grid = d.reshape(10, 24, 3)
    assert np.all(np.diff(np.arctan2(grid[..., 1], grid[..., 0]), axis=1) > 0)  # port->starboard
    assert np.all(np.diff(-grid[..., 2], axis=0) < 0)  # top row first
    assert len(np.unique(np.round(d, 12), axis=0)) == 240


def test_sphere_dead_ahead_and_empty_water() -> None:
    sonar = Sonar(n_azimuth=3, n_elevation=3, fov_azimuth=math.radians(20), fov_elevation=0.2)
    obstacles = pack([Sphere((6.0, 0.0, 0.0), 2.0)])
    rot = body_to_earth(np.zeros(1), np.zeros(1))
    ranges, true = sonar.scan(obstacles, np.zeros((1, 3)), rot)
    assert ranges[0, 1, 1] == pytest.approx(4.0)  # centre beam: 6 - 2
    # the beam at azimuth 10 deg (starboard): near root of |t u - c| = r
    a = math.radians(10.0)
    disc = 4.0 - 36.0 * math.sin(a) ** 2
    assert ranges[0, 1, 2] == pytest.approx(6 * math.cos(a) - math.sqrt(disc))
    empty, _ = sonar.scan(pack([]), np.zeros((1, 3)), rot)
    assert np.all(empty == sonar.max_range)


def test_sonar_turns_with_the_body() -> None:
    sonar = Sonar()
    obstacles = pack([Sphere((0.0, 5.0, 0.0), 1.0)])  # due east
    ahead = body_to_earth(np.zeros(1), np.array([math.pi / 2]))
    away = body_to_earth(np.zeros(1), np.array([-math.pi / 2]))
    r_ahead, _ = sonar.scan(obstacles, np.zeros((1, 3)), ahead)
    r_away, _ = sonar.scan(obstacles, np.zeros((1, 3)), away)
    assert r_ahead.min() == pytest.approx(4.0, abs=0.05) and np.all(r_away == sonar.max_range)
    pts = sonar.hit_points(np.zeros(3), ahead[0], r_ahead[0])
    assert len(pts) == np.sum(r_ahead < sonar.max_range) > 0
    assert np.allclose(np.linalg.norm(pts - [0.0, 5.0, 0.0], axis=-1), 1.0)


def test_beams_and_hit_points_turn_with_the_body() -> None:
    # beams at azimuth -45, 0, +45 deg (port to starboard); yawed 90 deg, forward is east (+y)
    sonar = Sonar(n_azimuth=3, n_elevation=1, fov_azimuth=math.pi / 2, fov_elevation=0.1)
    rot = body_to_earth(np.zeros(1), np.array([math.pi / 2]))
    c = math.sqrt(0.5)
    east = np.array([[c, c, 0.0], [0.0, 1.0, 0.0], [-c, c, 0.0]])
    assert sonar.directions(rot)[0] == pytest.approx(east, abs=1e-12)
    pitched = body_to_earth(np.array([0.3]), np.zeros(1))  # nose up: the centre beam climbs
    assert sonar.directions(pitched)[0, 1] == pytest.approx([math.cos(0.3), 0, -math.sin(0.3)])
    p = np.array([1.0, 2.0, 3.0])
    pts = sonar.hit_points(p, rot[0], np.array([[2.0, sonar.max_range, 3.0]]))
    assert pts == pytest.approx(np.array([p + 2.0 * east[0], p + 3.0 * east[2]]), abs=1e-12)


def test_noise_and_dropout_are_seeded() -> None:
    sonar = Sonar(noise_std=0.1, dropout=0.2)
    obstacles = pack([Sphere((5.0, 0.0, 0.0), 3.0)])
    rot = body_to_earth(np.zeros(1), np.zeros(1))
    a, true = sonar.scan(obstacles, np.zeros((1, 3)), rot, [np.random.default_rng(3)])
    b, _ = sonar.scan(obstacles, np.zeros((1, 3)), rot, [np.random.default_rng(3)])
    c, _ = sonar.scan(obstacles, np.zeros((1, 3)), rot, [np.random.default_rng(4)])
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    hit = true < sonar.max_range
    dropped = (a == sonar.max_range) & hit
    assert 0.1 < dropped.sum() / hit.sum() < 0.3
    kept = hit & ~dropped
    assert 0.05 < np.std(a[kept] - true[kept]) < 0.15
    assert np.all((a >= 0) & (a <= sonar.max_range))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_azimuth": 0}, "n_azimuth"),
        ({"max_range": -1.0}, "max_range"),
        ({"dropout": 1.5}, "dropout"),
        ({"dropout": -0.01}, "dropout"),
        ({"dropout": float("nan")}, "dropout"),
        ({"noise_std": float("nan")}, "noise_std"),
        ({"noise_std": -0.1}, "noise_std"),
        ({"blank": 1}, "blank"),
    ],
)
def test_bad_sonar_names_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        Sonar(**kwargs)


# ---------------------------------------------------------------- the measurement model

R = 10.0
N_VEHICLES = 500  # 500 x 240 = 120,000 beams per draw


def _measure(sonar: Sonar, r: float | np.ndarray, seed: int = 0) -> np.ndarray:
    """``sonar.measure`` of N_VEHICLES scans whose every beam has exact range ``r``, one
    generator per vehicle."""
    true = np.broadcast_to(np.asarray(r, dtype=float), (N_VEHICLES, *sonar.shape)).copy()
    rngs = [np.random.default_rng([seed, i]) for i in range(N_VEHICLES)]
    return sonar.measure(true, rngs)


def _state(rng: np.random.Generator) -> dict:
    return rng.bit_generator.state


def test_range_noise_is_gaussian_with_the_configured_std() -> None:
    std = 0.2
    err = (_measure(Sonar(noise_std=std), 5.0) - 5.0).ravel()  # 25 std from either end: no clip
    n = err.size
    # bounds of 5 standard errors: the mean's is std / sqrt(n), the sample std's std / sqrt(2n)
    assert abs(err.mean()) < 5 * std / math.sqrt(n)
    assert abs(err.std() - std) < 5 * std / math.sqrt(2 * n)
    # Gaussian, not merely the right std: 68.27% within one std, 95.45% within two
    for k, p in ((1, 0.682689), (2, 0.954500)):
        inside = np.mean(np.abs(err) < k * std)
        assert abs(inside - p) < 5 * math.sqrt(p * (1 - p) / n)


def test_noisy_ranges_are_clipped_to_zero_and_max_range() -> None:
    std = 0.5
    sonar = Sonar(noise_std=std)
    near, far = _measure(sonar, 0.1), _measure(sonar, R - 0.1)
    assert near.min() == 0.0 and far.max() == R and near.max() < R and far.min() > 0.0
    # P(0.1 + e <= 0) = Phi(-0.1 / std), and the same for P(R - 0.1 + e >= R)
    p = 0.5 * math.erfc(0.1 / std / math.sqrt(2))
    n = near.size
    for frac in (np.mean(near == 0.0), np.mean(far == R)):
        assert abs(frac - p) < 5 * math.sqrt(p * (1 - p) / n)


def test_beams_without_an_echo_stay_at_max_range_under_noise() -> None:
    r = np.where(np.arange(24) % 2 == 0, R, 4.0)  # every other column sees nothing
    m = _measure(Sonar(noise_std=0.3), r)
    assert np.all(m[..., ::2] == R) and np.all(m[..., 1::2] < R)


@pytest.mark.parametrize("p", [0.05, 0.3, 0.9])
def test_dropout_loses_the_configured_fraction_of_echoes(p: float) -> None:
    m = _measure(Sonar(dropout=p), 4.0)
    dropped = m == R
    assert np.all(m[~dropped] == 4.0)  # the others are exact
    n = m.size
    assert abs(dropped.mean() - p) < 5 * math.sqrt(p * (1 - p) / n)
    # independent per beam: the fraction is the same in every beam position
    per_beam = dropped.mean(axis=0)
    assert np.all(np.abs(per_beam - p) < 5 * math.sqrt(p * (1 - p) / N_VEHICLES))


def test_dropout_one_and_blank_read_max_range_everywhere() -> None:
    assert np.all(_measure(Sonar(dropout=1.0), 3.0) == R)
    rng = np.random.default_rng(5)
    before = _state(rng)
    blanked = Sonar(blank=True, noise_std=0.5, dropout=0.5)
    true = np.full((1, *blanked.shape), 3.0)
    assert np.all(blanked.measure(true, [rng]) == R) and np.all(true == 3.0)
    assert _state(rng) == before  # blanking draws nothing
    assert blanked.blank and not blanked.noisy and not blanked.exact


def test_noise_and_dropout_together() -> None:
    std, p = 0.2, 0.25
    m = _measure(Sonar(noise_std=std, dropout=p), 5.0)
    dropped = m == R
    n = m.size
    assert abs(dropped.mean() - p) < 5 * math.sqrt(p * (1 - p) / n)
    err = m[~dropped] - 5.0
    assert abs(err.std() - std) < 5 * std / math.sqrt(2 * err.size)


def test_exact_sonar_returns_the_exact_ranges_and_draws_nothing() -> None:
    sonar = Sonar()
    assert sonar.exact and not sonar.noisy
    true = np.full((2, *sonar.shape), 3.0)
    rngs = [np.random.default_rng(1), np.random.default_rng(2)]
    before = [_state(r) for r in rngs]
    assert sonar.measure(true, rngs) is true and sonar.measure(true, None) is true
    assert [_state(r) for r in rngs] == before
    noisy = Sonar(noise_std=0.1)
    noisy.measure(true, rngs)
    assert [_state(r) for r in rngs] != before  # (the check above can fail)
    with pytest.raises(ValueError, match="one generator per vehicle"):
        noisy.measure(true, rngs[:1])


def test_each_vehicle_draws_from_its_own_generator() -> None:
    sonar = Sonar(noise_std=0.2, dropout=0.1)
    true = np.full((3, *sonar.shape), 5.0)
    together = sonar.measure(true, [np.random.default_rng(s) for s in (7, 8, 9)])
    for i, s in enumerate((7, 8, 9)):
        alone = sonar.measure(true[i : i + 1], [np.random.default_rng(s)])
        assert np.array_equal(together[i], alone[0])
    # the draws do not depend on the scene: the same generator gives the same errors at any range
    a = sonar.measure(np.full((1, *sonar.shape), 5.0), [np.random.default_rng(7)])
    b = sonar.measure(np.full((1, *sonar.shape), 6.0), [np.random.default_rng(7)])
    assert np.array_equal(a == R, b == R) and np.allclose((b - a)[a < R], 1.0)


# ---------------------------------------------------------------- the sonar in the env

NOISY = Sonar(noise_std=0.2, dropout=0.1)
#: a sphere 7 m dead ahead of a still vehicle: about 40 of the 240 beams see it
AHEAD = dict(
    name="Ahead", start=(0.0, 0.0, 0.0), goal=(20.0, 0.0, 0.0), current=NoCurrent(),
    randomize=False, max_rate=None, obstacles=(Sphere((7.0, 0.0, 0.0), 2.0),),
)  # fmt: skip


def _sonar_frames(seed: int, sonar: Sonar, steps: int = 20) -> np.ndarray:
    """The sonar observations of a straight run towards the sphere (2 m short of it)."""
    env = AUVEnv(Task(**AHEAD, sonar=sonar))
    obs, _ = env.reset(seed=seed)
    frames = [obs["sonar"].copy()]
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(2, np.float32))
        frames.append(obs["sonar"].copy())
    return np.stack(frames)


def test_noisy_observations_are_seeded_by_the_env() -> None:
    # randomize=False: the scene is the same for every seed, only the noise differs
    a, b, c = _sonar_frames(3, NOISY), _sonar_frames(3, NOISY), _sonar_frames(4, NOISY)
    exact = _sonar_frames(3, Sonar())
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    seen = exact < 1.0
    assert seen.sum() > 500  # the sphere is in view, so there is noise to see
    assert not np.array_equal(a[seen], exact[seen])
    assert np.all(a[~seen] == 1.0)  # no false echoes
    lost = np.mean(a[seen] == 1.0)  # dropout 0.1 of about 40 x 21 echoes
    assert 0.05 < lost < 0.15


def test_an_exact_sonar_does_not_advance_the_generator() -> None:
    # randomize=False: the reset draws nothing either, so only the sonar could advance it
    for sonar, advances in ((Sonar(), False), (Sonar(blank=True), False), (NOISY, True)):
        env = AUVEnv(Task(**AHEAD, sonar=sonar))
        env.reset(seed=9)
        for _ in range(5):
            env.step(np.zeros(2, np.float32))
        fresh = np.random.Generator(np.random.PCG64(np.random.SeedSequence(9)))
        moved = env.np_random.bit_generator.state != fresh.bit_generator.state
        assert moved is advances, sonar
        assert env.np_random_seed == 9


def test_blanked_sonar_observes_nothing_but_the_truth_keeps_the_scene() -> None:
    env = AUVEnv(Task(**AHEAD, sonar=Sonar(blank=True)))
    obs, info = env.reset(seed=0)
    truth = env.truth()
    assert np.all(obs["sonar"] == 1.0)
    assert np.all(truth.measured_ranges == R)
    assert info["sonar_ranges"].min() < 5.5  # exact: the sphere's near side is 5 m ahead
    assert np.array_equal(truth.sonar_ranges[0], info["sonar_ranges"])
    obs, *_, info = env.step(np.zeros(2, np.float32))
    assert np.all(obs["sonar"] == 1.0) and info["sonar_ranges"].min() < 5.5


@pytest.mark.parametrize("sonar", [Sonar(), NOISY, Sonar(blank=True)])
def test_truth_carries_the_measured_ranges_of_the_observation(sonar: Sonar) -> None:
    venv = AUVVectorEnv(Task(**AHEAD, sonar=sonar), 3, autoreset_mode=AutoresetMode.DISABLED)
    obs, info = venv.reset(seed=[1, 2, 3])
    for _ in range(3):
        truth = venv.truth()
        assert np.array_equal((truth.measured_ranges / R).astype(np.float32), obs["sonar"])
        assert np.array_equal(truth.sonar_ranges, info["sonar_ranges"])
        assert np.array_equal(truth.slot(1).measured_ranges, truth.measured_ranges[1])
        if sonar.exact:
            assert truth.measured_ranges is truth.sonar_ranges
        else:
            assert not np.array_equal(truth.measured_ranges, truth.sonar_ranges)
        obs, _, _, _, info = venv.step(np.zeros((3, 2), np.float32))


def test_a_hand_built_truth_measures_exactly() -> None:
    ranges = np.full((10, 24), 4.0)
    truth = VehicleTruth(Task(), np.zeros(5), np.zeros(3), 0.0, ranges, None, 0)
    assert truth.measured_ranges is ranges
