# snake train r2: R2 (AF-/MPF-learning), the regulator of the CPG's sensory feedback in
# snake/ContactMaze-v0 with a frozen C1 on the tonic inputs. One option: PPOC = PPO here.
# Override with `snake train r2 --config FILE` and/or `--set key=value` (docs/configs.md).
r2:
  env_id: snake/ContactMaze-v0
  algo: ppoc
  policy: MlpPolicy
  n_envs: 8                # simulated robots in parallel, 4 per process on 2 cores (docs/controllers.md, Throughput)
  n_timesteps: 1000000
  checkpoint_every: 20480
  eval_every: 0            # env steps between validation evaluations (0: none; --eval-every, docs/learning.md)
  eval_goals: 50           # validation goals per evaluation (seeds 1e9 + i)
  episode: goal            # one goal per episode in a fresh obstacle field ("paper": goals resampled in one maze)
  max_obstacle_level: 4    # last level of the obstacle curriculum (0: the paper's maze only; docs/envs.md)
  reward: task             # terminal success/failure reward + potential shaping ("paper": w1 R_goal + w2 R_att)
  goal_timeout: 30.0       # a goal still open after this long [s] fails ("timeout")
  warm_start: reflex       # behaviour clone of the local reflex ("none": random weights)
  failure: resample        # the paper: a jam / moving-away failure resamples the goal (episode: paper only; "terminate": it ends the episode)
  n_steps: 256             # per env: a rollout of 8 x 256 = 2048 transitions
  batch_size: 256
  n_epochs: 5
  learning_rate: 3.0e-5
  gamma: 0.997            # horizon 1 / (1 - gamma) = 333 steps = 11 s, a maze trial's mean time to goal
  gae_lambda: 0.95
  ent_coef: 0.0
  deliberation_cost: 0.0
  normalize_termination_advantage: true  # termination advantages over their rollout std (xi in those units)
  normalize_reward: true   # rewards over the running std of the discounted return (SB3 VecNormalize norm_reward)
  reward_clip: 10.0        # bound of the scaled rewards
  clip_grad_per_head: true # each loss's gradient (policy, value, option, termination) clipped to max_grad_norm alone
  value_warmup_steps: 0    # env steps at the start in which only the critic learns (0: none)
  value_warmup_learning_rate: null  # the critic's rate during the warm-up (null: the schedule's)
  numpy_rollouts: true     # act in rollouts with the numpy copy of the networks (same numbers as torch)
  mask_unused_actions: false  # true: leave the actions the event trigger discarded out of the policy gradient (docs/configs.md)
  policy_kwargs:
    log_std_init: -1.5
    net_arch: [64, 64]
  device: cpu
