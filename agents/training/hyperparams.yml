# PPO hyperparameters, one block per env id (rl-baselines3-zoo style). `default` applies to
# ids without a block of their own. Keys are PPO's keyword arguments plus:
#   n_envs       members of the batched vector env (one kernel call per step for all)
#   n_timesteps  training budget in env steps (train.py --timesteps overrides it)
#   normalize    VecNormalize options, or false
#   env_kwargs   keyword arguments of the env (train.py --env-kwargs adds to them)
#   noise_hold   env steps each draw of the Gaussian exploration noise is held (default 1,
#                a fresh draw every step; agents/training/held_noise.py; not with use_sde)
# Why these values (docs/BASELINES.md has the sweep): the reward is dense and per step, an
# action acts within a few control intervals and the locking window spans ~20 of them, so
# a short horizon (gamma 0.95) suffices; the observation mixes radii deviations of ~0.01
# with a′ up to 8, so observations are normalised; rewards lie in [0, 1] (a blow-up -10),
# so they are not. A rollout of 16 x 128 steps is ~10 episodes; 40960 steps (20 rollouts)
# are the budget of docs/BASELINES.md, whose runs took 28-174 s each on 2 shared cores.
default: &default
  policy: MlpPolicy
  n_envs: 16
  n_timesteps: 40960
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

# The per-id changes below are the winners of the tuning sweep in docs/BASELINES.md
# (selected on training returns, then run over 3 seeds); the rest is the default block.
drop_env/DropLocking-v0:
  <<: *default
  # The lock score stays 0 for ~57 steps after a forcing is switched on, so exploration
  # must hold an action for that long: gSDE's noise, drawn once per rollout, does; a
  # fresh Gaussian draw every step never finds a reward (initial block: 0 on 3 seeds).
  use_sde: true
  sde_sample_freq: -1

drop_env/DropPolygon-v0:
  <<: *default
  # A narrower initial policy (std e^-1) keeps the strong forcing the task rewards.
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.0

# v1 (the lower action box, 150-step episodes of 4 time units each, 750 steps for Shape):
# every v1 block is the winner of `python -m agents.search --id ID --algo ALGO --trials N
# --timesteps 16384` (Optuna TPE over learning rate, gamma, entropy bonus, clipping, initial
# exploration width and, for RecurrentPPO, the LSTM's width; scored on the validation
# seeds; docs/BASELINES.md lists the trials). Locking keeps gSDE's exploration (one noise
# matrix per rollout holds a forcing long enough for a lock to appear); Shape has the
# MultiInput policies with only `observation` normalised (the goal one-hots pass as they are).

# agents.search winner (6 trials x 16384 steps, seed 0, validation seeds)
drop_env/DropPolygon-v1:
  <<: *default
  learning_rate: 0.000346
  gamma: 0.95
  ent_coef: 0.001
  clip_range: 0.2
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.1

# Locking: exploration noise held for a rollout and RecurrentPPO's slower optimisation, the
# best of the exploration comparison (python -m agents.studies.exploration, docs/EXPLORATION.md:
# 8 variants x 5 seeds x 40960 steps); before it, the agents.search winner (gSDE,
# learning_rate 0.000148, gamma 0.9, clip_range 0.2), whose runs all fell into the trap.
drop_env/DropLocking-v1:
  <<: *default
  noise_hold: 128
  learning_rate: 0.000194
  gamma: 0.99
  ent_coef: 0.01
  clip_range: 0.1
  n_epochs: 4
  batch_size: 1024
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.78

drop_env/DropLocking-v2:
  <<: *default
  noise_hold: 128
  learning_rate: 0.000194
  gamma: 0.99
  clip_range: 0.1
  n_epochs: 4
  batch_size: 1024
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.78

# agents.search winner (4 trials x 16384 steps, seed 0, validation seeds)
drop_env/DropShape-v1:
  <<: *default
  policy: MultiInputPolicy
  normalize:
    norm_obs: true
    norm_reward: false
    norm_obs_keys: [observation]
  learning_rate: 0.000647
  gamma: 0.9
  ent_coef: 0.01
  clip_range: 0.1
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -0.942

# RecurrentPPO (sb3-contrib; train.py --algo recurrent-ppo). Blocks keyed
# `recurrent-ppo:<id>`, which rl_zoo3 never looks up; `recurrent-ppo:default` serves ids
# without one. The LSTM (one layer) sees the observation history, which the Box
# observation summarises only over the last control interval. sb3-contrib's update steps
# through each minibatch's sequences one time step at a time in Python, so its cost grows
# with the number of minibatches: 2 minibatches of 1024 steps and 4 epochs keep it near
# PPO's; the critic gets no LSTM of its own (half the recurrent work).
recurrent-ppo:default: &recurrent
  <<: *default
  policy: MlpLstmPolicy
  batch_size: 1024
  n_epochs: 4
  policy_kwargs:
    net_arch: [64]
    lstm_hidden_size: 32
    n_lstm_layers: 1
    enable_critic_lstm: false

# agents.search winner (6 trials x 16384 steps, seed 0, validation seeds)
recurrent-ppo:drop_env/DropPolygon-v1:
  <<: *recurrent
  learning_rate: 0.00106
  gamma: 0.9
  ent_coef: 0.001
  clip_range: 0.1
  policy_kwargs:
    net_arch: [64]
    lstm_hidden_size: 16
    n_lstm_layers: 1
    enable_critic_lstm: false
    log_std_init: -0.0754

# agents.search winner (4 trials x 16384 steps, seed 0, validation seeds)
recurrent-ppo:drop_env/DropLocking-v1:
  <<: *recurrent
  use_sde: true
  sde_sample_freq: -1
  learning_rate: 0.000194
  gamma: 0.99
  ent_coef: 0.01
  clip_range: 0.1
  policy_kwargs:
    net_arch: [64]
    lstm_hidden_size: 16
    n_lstm_layers: 1
    enable_critic_lstm: false
    log_std_init: -1.76

# agents.search winner (4 trials x 16384 steps, seed 0, validation seeds)
recurrent-ppo:drop_env/DropShape-v1:
  <<: *recurrent
  policy: MultiInputLstmPolicy
  normalize:
    norm_obs: true
    norm_reward: false
    norm_obs_keys: [observation]
  learning_rate: 0.00107
  gamma: 0.95
  ent_coef: 0.01
  clip_range: 0.2
  policy_kwargs:
    net_arch: [64]
    lstm_hidden_size: 32
    n_lstm_layers: 1
    enable_critic_lstm: false
    log_std_init: -0.244

# SAC (stable-baselines3; train.py --algo sac) and TQC (sb3-contrib; --algo tqc). Blocks
# keyed `sac:<id>` and `tqc:<id>` (rl_zoo3 never looks them up), `sac:default` and
# `tqc:default` for ids without one. Keys are OffPolicyConfig's (agents/training/hyperparams.py):
# the algorithm's keyword arguments plus n_envs, n_timesteps, normalize, env_kwargs and
# `her` (HerReplayBuffer's options on a goal-conditioned env: true is n_sampled_goal 4,
# strategy future, copy_info_dict, so that a relabelled reward keeps the control cost).
# How they were chosen: rl-baselines3-zoo's SAC/TQC blocks for continuous control
# (PyBullet: lr 7.3e-4..3e-4, batch 256, tau 0.02, one gradient step per env step,
# entropy coefficient learned, [256, 256]-sized nets; TQC: 25 quantiles, 2 critics, the top
# 2 per net dropped; the Fetch HER blocks: future strategy, 4 sampled goals), with what
# this task changes: gamma 0.95 and normalised observations as PPO's blocks (above, the
# same reasons), PPO's budget of 40960 env steps and a buffer that holds all of them
# (a checkpoint saves the whole buffer), 8 members (one batched kernel call per step)
# with 2 gradient steps after each step of all of them: a quarter of the zoo's one per
# env step, as on two CPU cores the updates, not the env, are the cost of an off-policy
# run (benchmarks/bench_train.py --algo sac shows the split). Updates start after every
# member's first episode (8 x 150 steps; 8 x 750 for Shape, where HER needs finished
# episodes). No search was run for these blocks (agents.search varies PPO's blocks only).
sac:default: &sac
  policy: MlpPolicy
  n_envs: 8
  n_timesteps: 40960
  learning_rate: 3.0e-4
  buffer_size: 40960
  learning_starts: 1200
  batch_size: 256
  tau: 0.02
  gamma: 0.95
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto
  target_entropy: auto
  use_sde: false
  policy_kwargs:
    net_arch: [256, 256]
  her: true
  normalize:
    norm_obs: true
    norm_reward: false
  env_kwargs: {}

tqc:default: &tqc
  <<: *sac
  top_quantiles_to_drop_per_net: 2
  policy_kwargs:
    net_arch: [256, 256]
    n_quantiles: 25
    n_critics: 2

sac:drop_env/DropPolygon-v1: {<<: *sac}
sac:drop_env/DropLocking-v1: {<<: *sac}
sac:drop_env/DropPolygon-v2: {<<: *sac}
sac:drop_env/DropLocking-v2: {<<: *sac}
tqc:drop_env/DropPolygon-v1: {<<: *tqc}
tqc:drop_env/DropLocking-v1: {<<: *tqc}
tqc:drop_env/DropPolygon-v2: {<<: *tqc}
tqc:drop_env/DropLocking-v2: {<<: *tqc}

# Shape: the MultiInput policy, only `observation` normalised (the goal one-hots pass as
# they are), HER's buffer, updates from the end of the members' first 750-step episodes.
sac:drop_env/DropShape-v1: &sac_shape
  <<: *sac
  policy: MultiInputPolicy
  learning_starts: 6000
  normalize:
    norm_obs: true
    norm_reward: false
    norm_obs_keys: [observation]
sac:drop_env/DropShape-v2: {<<: *sac_shape}
tqc:drop_env/DropShape-v1: &tqc_shape
  <<: *tqc
  policy: MultiInputPolicy
  learning_starts: 6000
  normalize:
    norm_obs: true
    norm_reward: false
    norm_obs_keys: [observation]
tqc:drop_env/DropShape-v2: {<<: *tqc_shape}
