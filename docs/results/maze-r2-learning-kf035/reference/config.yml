# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 200 --workers 2 --methods c1 af-local --out docs/results/maze-r2-learning-kf035/reference
maze:
  seed: 2000
  methods: [c1, af-local]
  goals: 200
  runs: []
  dr: false
  workers: 2
  max_steps: null
