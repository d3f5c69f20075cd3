# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 200 --workers 1 --methods c1 af-local mpf-local --out docs/results/maze-1M-kf035/reference
maze:
  seed: 2000
  methods: [c1, af-local, mpf-local]
  goals: 200
  runs: []
  dr: false
  workers: 1
  max_steps: null
