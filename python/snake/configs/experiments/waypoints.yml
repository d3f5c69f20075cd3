# snake experiment waypoints: square and triangle targets among dense cans (section 5).
waypoints:
  seed: 0                  # figure orientation, can grid and controller
  methods: [af-local, af-learning]
  tasks: [square, triangle]
  size: 1.0                # side of the figure [m]
  c: 0.5                   # free-response input c of the CPG
  max_steps: null          # control steps per run; null = the task's 120 s
  cans: dense              # dense: the can grid of the paper's figure; none: free space
  trials: 1                # seeds per method and task: seed .. seed + trials - 1
  workers: 1               # parallel worker processes
  dr: false                # Table II domain randomization
  runs: []                 # METHOD=POLICY files instead of the shipped policy (one per seed)
  quick:
    max_steps: 150
