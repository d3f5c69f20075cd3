# snake experiment maze: maze success of every method (docs/results.md, section 1).
# Override with `--config FILE`, `--set key=value` or the command's flags (docs/configs.md).
maze:
  seed: 0                  # goal k uses seed `seed + k` (results: --seed 2000)
  methods: [c1, af-local, mpf-local, af-learning, mpf-learning, c1+]
  goals: 200               # goals per policy
  runs: []                 # METHOD=POLICY files instead of the shipped policy (one per seed)
  dr: false                # Table II domain randomization
  workers: 1               # processes running (method, policy) jobs in parallel
  max_steps: null          # control steps per goal; null = the maze task's limit
  quick:                   # --quick: a pipeline check of a few seconds
    goals: 3
    max_steps: 150
