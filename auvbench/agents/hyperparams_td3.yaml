# TD3 hyperparameters per task (auvbench.agents.config.TD3Config; literal values only).
# Layers: default < task section < quick (with --quick) < command-line overrides (-params).
# Step counts are totals over all envs; callback frequencies are divided by n_envs for SB3.
# The budget and evaluation block (total_timesteps .. curriculum) is the same in every
# algorithm's file, so algorithms are compared at equal env-step budgets
# (tests/agents/test_algos.py checks it).

default:
  learning_rate: 1.0e-3     # SB3 / rl-zoo default for TD3; constant
  gamma: 0.995              # ~200-step horizon: a GNRON episode is ~210 steps (21 s)
  buffer_size: 300000       # the last ~1,400 episodes (as SAC)
  learning_starts: 2000     # random actions first, to fill the buffer with varied approaches
  batch_size: 256
  tau: 0.005                # target networks: Polyak averaging (SB3 default)
  train_freq: 1             # one update per vector step of one gradient step (as SAC)
  gradient_steps: 1
  policy_delay: 2           # the actor and the targets follow every second critic update
  target_policy_noise: 0.2  # target smoothing (SB3 defaults)
  target_noise_clip: 0.5
  action_noise: 0.1         # Gaussian exploration noise, std 0.1 of the largest turn per step
  net_arch: {pi: [64, 64], qf: [64, 64]}  # PPO's size (SB3's TD3 default is [400, 300]): the
                            # same capacity for every algorithm, and about 2-2.5x the steps
                            # per CPU second of 256 x 256 on one core (README, Performance)
  activation: relu
  norm_obs: true
  norm_obs_keys: [goal, current, attitude]   # as PPO: the sonar is already in [0, 1]
  norm_reward: false        # the critic learns returns directly; scaling them by a running std
                            # that drifts makes the replayed targets inconsistent
  clip_obs: 10.0
  clip_reward: 10.0
  n_envs: 4                 # the native batched env; fewer envs than PPO: each vector step
                            # pays one gradient step (as SAC), and 4 envs keep ~4 transitions per step
  # --- budget and evaluation protocol: identical for every algorithm ---
  total_timesteps: 1000000
  eval_freq: 20000
  n_eval_episodes: 20
  select: best
  stop_success: 1.0
  stop_patience: 2
  checkpoint_freq: 50000     # a resume point every 50,000 steps (the replay buffer is not
                            # kept: a resumed run refills it, so its agent differs)
  env: {}
  curriculum: {start: 1.5, end: 0.02, factor: 0.7, promote_at: 0.8, window: 50}

GNRON: {}

UTrap: {}

Clutter: {}

Random: {}

# A small budget that finishes in well under a minute (tests, smoke runs, `--quick`).
quick:
  n_envs: 2
  total_timesteps: 1024
  eval_freq: 512
  n_eval_episodes: 2
  checkpoint_freq: 512
  select: final
  stop_success: null
  learning_starts: 256
  buffer_size: 4096
