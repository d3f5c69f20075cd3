# snake experiment escape: the goal-oriented escaping task (docs/results.md, section 3).
escape:
  seed: 0                  # trial k uses seed `seed + k` (the same pockets for every method)
  methods: [af-local, mpf-local, af-learning, mpf-learning, c1+, c1]
  c_values: [0.2, 0.5]     # free-response inputs c of the CPG (the paper's two groups)
  trials: 5                # trials per method and c (the paper: five)
  max_steps: null          # control steps per trial; null = the task's 120 s
  dr: false                # Table II domain randomization
  quick:
    trials: 1
    max_steps: 150
