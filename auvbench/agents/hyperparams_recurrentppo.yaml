# RecurrentPPO hyperparameters per task (auvbench.agents.config.RecurrentPPOConfig; literal
# values only): PPO's settings (hyperparams.yaml, where each is explained) with an LSTM in the
# actor and in the critic, for the partially observed sonar setting.
# Layers: default < task section < quick (with --quick) < command-line overrides (-params).
# The budget and evaluation block (total_timesteps .. curriculum) is the same in every
# algorithm's file (tests/agents/test_algos.py checks it).

default:
  learning_rate: {schedule: linear, start: 3.0e-4, end: 0.0}  # as PPO
  n_steps: 128              # per env: an LSTM is trained on sequences cut at rollout ends,
                            # so this is also the longest memory the gradient sees (12.8 s)
  batch_size: 256           # sb3-contrib splits it into whole sequences of one env
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  net_arch: {pi: [64, 64], vf: [64, 64]}   # MLPs after the LSTM, as PPO's
  activation: tanh
  log_std_init: -0.5
  ortho_init: true
  lstm_hidden_size: 64      # a small memory: what the sonar saw in the last seconds
  n_lstm_layers: 1
  shared_lstm: false
  enable_critic_lstm: true  # the critic gets its own LSTM (sb3-contrib default)
  norm_obs: true
  norm_obs_keys: [goal, current, attitude]
  norm_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
  n_envs: 16
  # --- budget and evaluation protocol: identical for every algorithm ---
  total_timesteps: 1000000
  eval_freq: 20000
  n_eval_episodes: 20
  select: best
  stop_success: 1.0
  stop_patience: 2
  checkpoint_freq: 50000     # a resume point at the first rollout start after every 50,000
                            # steps: a run killed later and resumed gives the same agent
  env: {}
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
  select: final
  stop_success: null
