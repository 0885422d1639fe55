# The PPO blocks the exploration comparison (agents/studies/exploration.py) starts from:
# agents/training/hyperparams.yml's blocks for the locking ids as they stood before it
# (DropLocking-v1: the agents.search winner, gSDE; DropLocking-v2: the default block).
# Kept as they were so that the comparison reruns as it ran after the registered blocks
# take its result.
drop_env/DropLocking-v1:
  batch_size: 256
  clip_range: 0.2
  ent_coef: 0.01
  env_kwargs: {}
  gae_lambda: 0.95
  gamma: 0.9
  learning_rate: 0.000148
  max_grad_norm: 0.5
  n_envs: 16
  n_epochs: 10
  n_steps: 128
  n_timesteps: 40960
  normalize:
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.78
    net_arch:
    - 64
    - 64
  sde_sample_freq: -1
  use_sde: true
  vf_coef: 0.5
drop_env/DropLocking-v2:
  batch_size: 256
  clip_range: 0.2
  ent_coef: 0.0
  env_kwargs: {}
  gae_lambda: 0.95
  gamma: 0.95
  learning_rate: 0.0003
  max_grad_norm: 0.5
  n_envs: 16
  n_epochs: 10
  n_steps: 128
  n_timesteps: 40960
  normalize:
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    net_arch:
    - 64
    - 64
  vf_coef: 0.5
