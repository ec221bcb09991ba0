# The algorithm comparison of issue 13: PPO, RecurrentPPO, SAC and TD3 on the three paper tasks,
# 5 training seeds each, at one EQUAL environment-step budget (60 runs).
#
#   auvbench sweep sweeps/algorithms.yaml --runs runs/algorithm-sweep --jobs 2
#
# Each algorithm trains with its own packaged settings (auvbench/agents/hyperparams*.yaml); the
# budget and evaluation block is the same in every file (validation every 20,000 steps on 20
# seeds, the best validated checkpoint exported, early stop after two validations at 100%).
# Only the total number of steps is set here, for all of them.
#
# Why 200,000 steps, not the files' 1,000,000: measured on this 2-core machine (one torch
# thread, `benchmarks/train_speed.py --steps 20000`, GNRON, native env, at load 5-6), training
# runs at 4,950 (PPO, 16 envs) and 187 (RecurrentPPO, 16 envs) steps per CPU second; SAC and
# TD3 (4 envs, one gradient step per 4 transitions, 64 x 64 networks as PPO's) at 480 and 730
# (at load 2-3; with SB3's 256 x 256 they made 143 and 206 at load 5-6). RecurrentPPO
# backpropagates through its LSTMs over 10 epochs. One seed of one task at 200,000 steps costs
# about 40 + 1,070 + 420 + 270 CPU s (PPO + RecurrentPPO + SAC + TD3, evaluations not counted),
# so the 60 runs take about 7.5 CPU-hours: about 4 hours on the 2 cores with --jobs 2 (PPO runs
# that stop early take less). At 1,000,000 steps it would be about 37 CPU-hours. The committed
# PPO agents first reached 90% validation success between 120,000 and 300,000 steps, so
# 200,000 shows which algorithms learn the tasks within the budget where PPO is at the edge
# (README "Learning agents" has the pilot's figures).
#
# Chunks: the runs go algorithm by algorithm in this file's order, and a rerun of the same
# command reuses every finished run, so the sweep can be stopped (Ctrl-C) and started again in
# chunks. Stop between runs where you can: an interrupted run resumes from its latest
# checkpoint (every 50,000 steps), and an off-policy run resumed so starts with an empty replay
# buffer (not bit-identical to an uninterrupted run). `--dry-run` lists each run's status.
#
# Afterwards: export the agents to models/algorithms/<task>/<algo>/seed<k>/ (what
# `auvbench reproduce` evaluates and tabulates):
#   python -c "from auvbench.experiments import learning, sweep; learning.export_sweep_agents(
#     'runs/algorithm-sweep', sweep.read_sweep('sweeps/algorithms.yaml'), 'models/algorithms')"
tasks: [GNRON, UTrap, Clutter]
seeds: 5
algos: [ppo, recurrentppo, sac, td3]
timesteps: 200000
vec: native
