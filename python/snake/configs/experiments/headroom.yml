# snake experiment headroom: C1 alone, fixed feedback rules and their per-goal oracle on the
# validation goals, per obstacle level (docs/learning.md, "Headroom").
# Override with `--config FILE`, `--set key=value` or the command's flags (docs/configs.md).
headroom:
  seed: 1000000000         # goal k uses seed `seed + k`: the validation goals of snake train --eval-every
  goals: 100               # validation goals per obstacle level
  levels: [0, 2, 4]        # obstacle levels: the paper's maze, the escape gaps, with escape pockets
  c1: null                 # C1 policy file; null = the shipped C1
  dr: false                # Table II domain randomization
  workers: 1               # processes running the (level, behaviour) trials in parallel
  max_steps: null          # control steps per goal; null = the maze task's limit
  quick:                   # --quick: a pipeline check of a few seconds
    goals: 2
    levels: [0, 4]
    max_steps: 150
