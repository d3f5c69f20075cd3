# snake train c1: C1, goal tracking on snake/GoalTracking-v0 with the goal curriculum.
# One entry per recipe, rl-baselines3-zoo style: run keys, then the PPOC hyperparameters.
# Override with `snake train c1 --config FILE` and/or `--set key=value` (docs/configs.md).
# The controller settings (K_f options, tonic map, ...) are not here: they come from
# snake.control.settings.ControllerSettings and are recorded in each run's recipe.json.
c1:
  env_id: snake/GoalTracking-v0
  algo: ppoc
  policy: MlpPolicy
  n_envs: 8                # simulated robots in parallel, 4 per process on 2 cores (docs/controllers.md, Throughput)
  n_timesteps: 1000000     # final env-step count; 0 = the behaviour clone only
  checkpoint_every: 20480  # env steps between checkpoints
  eval_every: 0            # env steps between validation evaluations on free goals (0: none)
  eval_goals: 50           # validation goals per evaluation (seeds 1e9 + i)
  max_level: 12            # last curriculum level (12: goals at any bearing)
  warm_start: steering     # behaviour clone of the steering teacher ("none": random weights)
  reward: task             # terminal success/failure reward + potential shaping ("paper": w1 R_goal + w2 R_att)
  goal_timeout: 30.0       # a goal still open after this long [s] fails ("timeout")
  teacher_kf: 0.5          # the teacher's K_f, one of the K_f options (docs/controllers.md)
  n_steps: 256             # per env: a rollout of 8 x 256 = 2048 transitions
  batch_size: 256
  n_epochs: 5
  learning_rate: 3.0e-5
  gamma: 0.997            # horizon 1 / (1 - gamma) = 333 steps = 11 s, a level-12 goal's time at 0.15 m/s
  gae_lambda: 0.95
  ent_coef: 0.0
  deliberation_cost: 0.01
  normalize_termination_advantage: true  # termination advantages over their rollout std (xi in those units)
  normalize_reward: true   # rewards over the running std of the discounted return (SB3 VecNormalize norm_reward)
  reward_clip: 10.0        # bound of the scaled rewards
  clip_grad_per_head: true # each loss's gradient (policy, value, option, termination) clipped to max_grad_norm alone
  value_warmup_steps: 0    # env steps at the start in which only the critic learns (0: none)
  value_warmup_learning_rate: null  # the critic's rate during the warm-up (null: the schedule's)
  numpy_rollouts: true     # act in rollouts with the numpy copy of the networks (same numbers as torch)
  policy_kwargs:
    log_std_init: -1.5
    net_arch: [64, 64]
  device: cpu
