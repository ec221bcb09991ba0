# The algorithm comparison of issue 13 on the benchmark suites: PPO, RecurrentPPO, SAC and TD3,
# each trained on each family's train split (every level mixed, as the family PPO agents of
# sweeps/suites.yaml), 5 training seeds, at one EQUAL budget of 200,000 environment steps
# (60 runs).
#
#   auvbench sweep sweeps/suites-algorithms.yaml --runs runs/suites-algorithms --jobs 2
#
# Rows: `auvbench reproduce` plays each agent on the certified test scenes of its family's
# cells (no blanked-sonar or train-scene rows: those stay with the family PPO agents), labelled
# ppo-200k, recurrentppo-200k, sac-200k and td3-200k. PPO is trained again here because the
# family PPO agents (row `ppo`) had up to 1,000,000 steps; the comparison's budget is the same
# for every algorithm (auvbench.experiments.suites.ALGORITHM_BUDGET, which the export checks).
#
# Settings: each algorithm's packaged file (auvbench/agents/hyperparams*.yaml), as in
# sweeps/algorithms.yaml; validation on the family's validation scenes, never a training scene.
#
# Cost, from the paper-task sweep's throughput (sweeps/algorithms.yaml, README "Performance"):
# about 40 + 1,070 + 420 + 270 CPU s per seed and family (PPO + RecurrentPPO + SAC + TD3), so
# about 7.5 CPU-hours for the 60 runs, plus the mixed tasks' scene draws at every reset (a
# Clutter hard scene takes 0.17 s). Measured (the sweep's summary, <runs>/sweep.csv; two runs at
# once on this 2-core machine, over three sessions): 551 run-minutes, about 4.6 hours of wall
# time; a run took PPO 1-4 min, RecurrentPPO 12-35, SAC 7-17, TD3 5-9. Stop and start it in
# chunks: a rerun reuses the finished runs and resumes an interrupted one from its latest
# checkpoint.
#
# Afterwards, export the agents to models/suites/<family>/algorithms/<algo>/seed<k>/:
#   python -c "from auvbench.experiments import suites, sweep; suites.export_suite_algorithm_agents(
#     'runs/suites-algorithms', sweep.read_sweep('sweeps/suites-algorithms.yaml'), 'models/suites')"
tasks: [GNRONFamily-mixed, UTrapFamily-mixed, ClutterFamily-mixed]
seeds: 5
algos: [ppo, recurrentppo, sac, td3]
timesteps: 200000
vec: native
