# snake train c1+: C1+, C1 trained further on the 19 maze observations of
# snake/ContactMaze-v0 (no sensory feedback); it starts from C1's weights.
# Override with `snake train c1+ --config FILE` and/or `--set key=value` (docs/configs.md).
c1+:
  env_id: snake/ContactMaze-v0
  algo: ppoc
  policy: MlpPolicy
  n_envs: 4
  n_timesteps: 1000000
  checkpoint_every: 20480
  n_steps: 512
  batch_size: 256
  n_epochs: 5
  learning_rate: 1.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  deliberation_cost: 0.01
  policy_kwargs:
    log_std_init: -0.5
    net_arch: [64, 64]
  device: cpu
