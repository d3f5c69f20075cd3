# snake experiment waypoints: effective settings of this run
# argv: snake experiment waypoints --methods c1 af-local mpf-local af-learning mpf-learning --seed 6100 --trials 100 --workers 2 --dr --out docs/results/waypoints-replication-dr
waypoints:
  seed: 6100
  methods: [c1, af-local, mpf-local, af-learning, mpf-learning]
  tasks: [square, triangle]
  size: 1.0
  c: 0.5
  max_steps: null
  cans: dense
  trials: 100
  workers: 2
  dr: true
  runs: []
