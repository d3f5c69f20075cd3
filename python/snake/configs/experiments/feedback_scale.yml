# snake experiment feedback-scale: the local reflex (AF and MPF) at each feedback gain, with C1
# on the tonic inputs, on the validation goals: the closed-loop choice of the feedback scale
# (ControllerSettings.feedback_gain) before any controller is trained with it or evaluated.
# Override with `--config FILE`, `--set key=value` or the command's flags (docs/configs.md).
feedback-scale:
  seed: 1000000000         # goal k uses seed `seed + k`: the validation goals of snake train --eval-every
  goals: 50                # validation goals per obstacle level
  levels: [0, 2, 4]        # obstacle levels: the paper's maze, the escape gaps, with escape pockets
  gains: [0.1, 0.2, 0.5, 1.0]  # the CPG receives gain * p (the paper: 1)
  c1: null                 # C1 policy file; null = the shipped C1
  dr: false                # Table II domain randomization
  workers: 1               # processes running the trials in parallel
  max_steps: null          # control steps per goal; null = the maze task's limit
  quick:                   # --quick: a pipeline check of a few seconds
    goals: 2
    levels: [0]
    gains: [0.2, 1.0]
    max_steps: 150
