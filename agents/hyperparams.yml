# PPO hyperparameters, one block per env id (rl-baselines3-zoo style). `default` applies to
# ids without a block of their own. Keys are PPO's keyword arguments plus:
#   n_envs       members of the batched vector env (one kernel call per step for all)
#   n_timesteps  training budget in env steps (train.py --timesteps overrides it)
#   normalize    VecNormalize options, or false
#   env_kwargs   keyword arguments of the env (train.py --env-kwargs adds to them)
# Why these values (docs/BASELINES.md has the sweep): the reward is dense and per step, an
# action acts within a few control intervals and the locking window spans ~20 of them, so
# a short horizon (gamma 0.95) suffices; the observation mixes radii deviations of ~0.01
# with a′ up to 8, so observations are normalised; rewards lie in [0, 1] (a blow-up -10),
# so they are not. A rollout of 16 x 128 steps is ~10 episodes; 24576 steps (12 rollouts)
# keep `python train.py` within ~5 minutes on 2 shared cores (docs/BASELINES.md).
default: &default
  policy: MlpPolicy
  n_envs: 16
  n_timesteps: 24576
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.95
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]
  normalize:
    norm_obs: true
    norm_reward: false
  env_kwargs: {}

drop_env/DropLocking-v0:
  <<: *default

drop_env/DropPolygon-v0:
  <<: *default
