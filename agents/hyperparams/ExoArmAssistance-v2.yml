# Hyperparameters for a residual agent on ExoArmAssistance-v2 (the person leads: exo_gym/leading), rl-baselines3-zoo style:
# one section per algorithm. The values are those of ExoArmResidual-v0.yml (a residual over a 1 kHz base controller,
# the same algorithms; not tuned on this task: tests/test_training_cli.py holds them equal).
sac:
  n_timesteps: 60000
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.95
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  use_sde: false
  policy_kwargs: {net_arch: [256, 256]}
  normalize: true
td3:
  n_timesteps: 60000
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.95
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  action_noise: {type: normal, sigma: 0.1}
  policy_kwargs: {net_arch: [256, 256]}
  normalize: true
ppo:
  n_timesteps: 200000
  policy: MlpPolicy
  n_envs: 2
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.95
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [256, 256], log_std_init: -2.0}
  normalize: true
sac-lite:
  n_timesteps: 60000
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.95
  tau: 0.02
  train_freq: 4
  gradient_steps: 1
  ent_coef: auto
  use_sde: false
  policy_kwargs: {net_arch: [256, 256]}
  normalize: true
sbx-sac:
  n_timesteps: 60000
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.95
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: {net_arch: [256, 256]}
  normalize: true
sbx-crossq:
  n_timesteps: 60000
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.95
  train_freq: 1
  gradient_steps: 1
  policy_delay: 3
  ent_coef: auto
  policy_kwargs: {net_arch: {pi: [256, 256], qf: [256, 256]}}
  normalize: true
sbx-tqc:
  n_timesteps: 60000
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.95
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  top_quantiles_to_drop_per_net: 2
  ent_coef: auto
  policy_kwargs: {net_arch: [256, 256]}
  normalize: true
