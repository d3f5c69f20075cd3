# snake experiment waypoints: effective settings of this run
# argv: snake experiment waypoints --methods c1 af-local af-learning --cans none --out docs/results/waypoints-free
waypoints:
  seed: 0
  methods: [c1, af-local, af-learning]
  tasks: [square, triangle]
  size: 1.0
  c: 0.5
  max_steps: null
  cans: none
