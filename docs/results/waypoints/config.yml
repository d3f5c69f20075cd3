# snake experiment waypoints: effective settings of this run
# argv: snake experiment waypoints --out docs/results/waypoints
waypoints:
  seed: 0
  methods: [af-local, af-learning]
  tasks: [square, triangle]
  size: 1.0
  c: 0.5
  max_steps: null
  cans: dense
