# PPO hyperparameters per task (auvbench.agents.config.PPOConfig; literal values only).
# Layers: default < task section < quick (with --quick) < command-line overrides.
# Step counts are totals over all envs; callback frequencies are divided by n_envs for SB3.
# Schedules are data: {schedule: linear, start: 3.0e-4, end: 0.0}.

default:
  learning_rate: {schedule: linear, start: 3.0e-4, end: 0.0}  # decays to 0 over the run: with a
                            # constant rate the policy at 0.02 m kept collapsing (collisions)
  n_steps: 128              # per env; rollout buffer = n_steps * n_envs = 2048
  batch_size: 256
  n_epochs: 10
  gamma: 0.995              # ~200-step horizon: a GNRON episode is ~210 steps (21 s)
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  net_arch: {pi: [64, 64], vf: [64, 64]}
  activation: tanh
  log_std_init: -0.5        # std 0.6 of the action (0.06 rad per step): precise enough to
                            # win training episodes at tight tolerances, still exploring
  ortho_init: true
  norm_obs: true
  norm_obs_keys: [goal, current, attitude]
  norm_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
  n_envs: 16                # all in one process (the native batched env by default): batched
                            # policy inference, one core
  total_timesteps: 1000000   # per run at most (the issue's budget); most runs stop earlier
  eval_freq: 20000
  n_eval_episodes: 20       # per evaluation: EVAL_SEEDS (learning curve) and VALIDATION_SEEDS
  # At 0.02 m the success of one run flips between 0 and 1 from one evaluation to the next (the
  # 20 episodes differ only by the start jitter, so they fail together: a few cm of drift in the
  # final approach). So a run exports its best policy on the validation seeds, not its last, and
  # stops once two validations in a row reach 100%.
  select: best
  stop_success: 1.0
  stop_patience: 2
  checkpoint_freq: 50000     # a resume point at the first rollout start after every 50,000
                            # steps: a run killed later and resumed gives the same agent
  env: {}
  # Goal-tolerance curriculum of the training episodes (evaluation always uses the task's own
  # 0.02 m): start at 1.5 m, multiply by 0.7 whenever 80% of the last 50 training episodes at
  # the current tolerance succeed, stop at 0.02 m (13 steps). `null` switches it off.
  # Starting at 0.5 m fails on GNRON: the straight approach grazes the sphere 1.1 m before G,
  # the agent learns to fear it and circles 3 m off; at 1.5 m the first successes come before
  # the sphere. Halving (factor 0.5) stalled one seed in three for 700k steps at 0.047 m: the
  # training success rate fell from 71% to 5% after the step and the approach degraded.
  curriculum: {start: 1.5, end: 0.02, factor: 0.7, promote_at: 0.8, window: 50}

GNRON: {}

UTrap: {}

Clutter: {}

Random: {}

# A small budget that finishes in well under a minute (tests, smoke runs, `--quick`).
quick:
  n_envs: 2
  n_steps: 128
  batch_size: 128
  total_timesteps: 1024
  eval_freq: 512
  n_eval_episodes: 2
  checkpoint_freq: 512
  select: final             # a smoke run exports its last policy
  stop_success: null
