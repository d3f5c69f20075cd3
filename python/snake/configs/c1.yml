# snake train c1: C1, goal tracking on snake/GoalTracking-v0 with the goal curriculum.
# One entry per recipe, rl-baselines3-zoo style: run keys, then the PPOC hyperparameters.
# Override with `snake train c1 --config FILE` and/or `--set key=value` (docs/configs.md).
# The controller settings (K_f options, tonic map, ...) are not here: they come from
# snake.control.settings.ControllerSettings and are recorded in each run's recipe.json.
c1:
  env_id: snake/GoalTracking-v0
  algo: ppoc
  policy: MlpPolicy
  n_envs: 4                # simulated robots in parallel (the paper trains 4)
  n_timesteps: 1000000     # final env-step count; 0 = the behaviour clone only
  checkpoint_every: 20480  # env steps between checkpoints
  max_level: 12            # last curriculum level (12: goals at any bearing)
  warm_start: steering     # behaviour clone of the steering teacher ("none": random weights)
  n_steps: 512
  batch_size: 256
  n_epochs: 5
  learning_rate: 3.0e-5
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  deliberation_cost: 0.01
  policy_kwargs:
    log_std_init: -1.5
    net_arch: [64, 64]
  device: cpu
