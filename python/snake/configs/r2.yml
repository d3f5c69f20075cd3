# snake train r2: R2 (AF-/MPF-learning), the regulator of the CPG's sensory feedback in
# snake/ContactMaze-v0 with a frozen C1 on the tonic inputs. One option: PPOC = PPO here.
# Override with `snake train r2 --config FILE` and/or `--set key=value` (docs/configs.md).
r2:
  env_id: snake/ContactMaze-v0
  algo: ppoc
  policy: MlpPolicy
  n_envs: 4
  n_timesteps: 1000000
  checkpoint_every: 20480
  warm_start: reflex       # behaviour clone of the local reflex ("none": random weights)
  n_steps: 512
  batch_size: 256
  n_epochs: 5
  learning_rate: 3.0e-5
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  deliberation_cost: 0.0
  policy_kwargs:
    log_std_init: -1.5
    net_arch: [64, 64]
  device: cpu
