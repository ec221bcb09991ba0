"""Benchmark suites: which cells and methods, reference certification, evaluation jobs, tables.

A **cell** is a task family at a level in a current regime, with a sensing and a vehicle regime
(:class:`SuiteCell`); a **suite** is cells x methods as data (:class:`Suite`). The full cross
(3 families x 4 levels x 6 current regimes x 4 sensing x 5 vehicle regimes) is far more than a
2-core machine evaluates in minutes, so the default suite (:func:`default_suite`) takes four
axes through one centre cell per family (level ``medium``, regime ``paper-jet``, exact sonar,
the paper's vehicle), and three crossed cells off them:

| axis | cells per family | varies |
|---|---|---|
| levels | 4 | easy, medium, hard, ood at ``paper-jet`` (a mild moving current) |
| current regimes | 6 more | still, jet-0.3, jet-0.7, jet-1.1, gyre, tail-jet at level medium |
| sensing | 2 more | sonar ``noisy``, ``degraded`` (medium, paper-jet) |
| vehicle | 2 more | turn rate 0.5 and 2 rad/s (medium, paper-jet) |
| crossed | 3 more | level hard: ``noisy`` sonar (paper-jet); ``tail-jet``; ``still`` |

The level axis sits in the mild paper jet so that the levels measure geometry: in the strong
jets MPF-VS often ends circling the goal (its approach guard against drift with the 0.02 m goal
tolerance), a method result that the current-regime axis shows, but that on the level axis
would mix a second difficulty into every level.

``tail-jet`` is the regime where the current helps (its jet flows along each route; the
reference's median time there is at most 0.85 of its still-water time on the same scenes, read
from the certification), and the hard ``still`` cell pairs the hard ``tail-jet`` cell's reference
times. That is 17 cells per family, 51 in all.

Methods: APF, APF-VS, MPF-VS (map and sonar perception), MPF without velocity synthesis, MPF-VS
with the paper's memoryless B(X) (``mpf-paper-b``), the obstacle-blind goal-seeker and the blind
detour (probes: a level they solve does not test perception; the detour flies one fixed waypoint
route per cell, chosen on its train scenes, :mod:`.blind`), the approach guard's ablation
(``mpf-vs-no-guard``, ``mpf-no-vs-no-guard``), and, where agents exist under
``models/suites/<family>/seed<k>/`` (one per family, trained on its train split) or
``models/suites/all/seed<k>/`` (the generalist), the PPO agents with the sonar blanked as a second
probe, and on train scenes for the generalisation gap.

**Certification** (:func:`certify`): every validation and test scene a suite uses is run by the
time-optimal reference; certified means it reached the goal. One CSV per scene set
(family, level, current regime) under ``suites/certified/``, one line per scene (family, level,
regime, split, scene seed, scene hash, solved, reference time, still-water straight-line time,
stated remaining error), rewritten atomically every few scenes, so an interrupted certification
resumes where it stopped; a line whose scene hash no longer matches the generator is redone.
Sensing and turn-rate regimes do not change a scene or its reference (the point-mass time), so
their cells use the certification of their scene set. Evaluation plays the certified scenes only
(the first ``test_scenes`` of the test split, less the uncertified ones, which the tables count
as dropped), one job per method x cell through :mod:`auvbench.runner` (``--jobs``, resume, Ray),
each writing a run folder with ``episodes.csv`` like every other job; the episode seed is the
scene seed.

**Tables** (:func:`build_suite_results`): from those run folders only. The headline is success
within 0.25 m of the goal (:data:`~.scoring.HEADLINE_RADIUS`; the paper's 0.02 m and the other
recorded radii beside it), with the scene-level statistics of :mod:`auvbench.experiments.stats`:
an agent's interval is the two-level bootstrap over training seeds and scenes, a scripted
planner's over its scenes, method differences pair by scene, and aggregates (IQM, mean,
optimality gap), wins / ties / losses and their mean difference resample the cells. Also: a
performance profile, success against radius, the calibration of the levels, the blind rows'
verdicts, the strong-current check (ref / ref(still) paired by scene) and generated findings.

The package, one module per concern (each imports only the ones above it):

| module | holds |
|---|---|
| :mod:`.spec` | the suite as data: :class:`SuiteCell`, :class:`SuiteMethod`, :class:`Suite` |
| :mod:`.certification` | the reference certification files and the certified scenes of a cell |
| :mod:`.agents` | the suite agents' folders and their export from training runs |
| :mod:`.blind` | the blind-detour probe's route per cell, chosen on train scenes |
| :mod:`.jobs` | a suite's evaluation jobs (run folders of :mod:`auvbench.experiments.jobs`) |
| :mod:`.sample_efficiency` | the learning side of the suite algorithm comparison |
| :mod:`.scoring` | one cell's statistics at every radius, and paired differences of rows |
| :mod:`.results` | the tables, figures and README block from the run folders |
"""

from __future__ import annotations

from auvbench.experiments.suites.agents import (
    ALGORITHM_BUDGET,
    algorithm_label,
    export_suite_agents,
    export_suite_algorithm_agents,
    suite_agent_dir,
    suite_agents,
    suite_algorithm_agents,
)
from auvbench.experiments.suites.certification import (
    CERT_CHUNK,
    CERT_COLUMNS,
    SCENES_KEY,
    CellScenes,
    cell_scenes,
    cert_path,
    certification_jobs,
    certified_cells,
    certify,
    certify_scene,
    check_certified_hashes,
    hash_mismatch,
    missing_certification,
    outdated_certification,
    read_certification,
    scene_of,
    stale_certification,
    train_digest,
    write_certification,
)
from auvbench.experiments.suites.jobs import (
    is_level_cell,
    play_cell,
    suite_jobs,
    suite_specs,
)
from auvbench.experiments.suites.results import (
    PROBE_LIMIT,
    STRONG_CURRENT_DIFFERENCE,
    SUITE_README_END,
    SUITE_README_START,
    SuiteResults,
    build_suite_results,
    update_readme,
)
from auvbench.experiments.suites.sample_efficiency import (
    SUITE_LEARNING_CSV,
    SUITE_LEARNING_MD,
    build_suite_learning,
    suite_learning_figure,
)
from auvbench.experiments.suites.spec import (
    AGENT_LABELS,
    ALGORITHMS_SUBDIR,
    BLANKED_SUFFIX,
    CENTRE_LEVEL,
    CENTRE_REGIME,
    CERTIFIED_DIR,
    GENERALIST_DIR,
    SCRIPTED_METHODS,
    SUITE_MODELS,
    Suite,
    SuiteCell,
    SuiteError,
    SuiteMethod,
    axis_cells,
    default_suite,
)

__all__ = [
    "AGENT_LABELS",
    "ALGORITHMS_SUBDIR",
    "ALGORITHM_BUDGET",
    "BLANKED_SUFFIX",
    "CENTRE_LEVEL",
    "CENTRE_REGIME",
    "CERTIFIED_DIR",
    "CERT_CHUNK",
    "CERT_COLUMNS",
    "CellScenes",
    "GENERALIST_DIR",
    "PROBE_LIMIT",
    "SCENES_KEY",
    "SCRIPTED_METHODS",
    "STRONG_CURRENT_DIFFERENCE",
    "SUITE_LEARNING_CSV",
    "SUITE_LEARNING_MD",
    "SUITE_MODELS",
    "SUITE_README_END",
    "SUITE_README_START",
    "Suite",
    "SuiteCell",
    "SuiteError",
    "SuiteMethod",
    "SuiteResults",
    "algorithm_label",
    "axis_cells",
    "build_suite_learning",
    "build_suite_results",
    "cell_scenes",
    "cert_path",
    "certification_jobs",
    "certified_cells",
    "certify",
    "certify_scene",
    "check_certified_hashes",
    "default_suite",
    "export_suite_agents",
    "export_suite_algorithm_agents",
    "hash_mismatch",
    "is_level_cell",
    "missing_certification",
    "outdated_certification",
    "play_cell",
    "read_certification",
    "scene_of",
    "stale_certification",
    "suite_agent_dir",
    "suite_agents",
    "suite_algorithm_agents",
    "suite_jobs",
    "suite_learning_figure",
    "suite_specs",
    "train_digest",
    "update_readme",
    "write_certification",
]
