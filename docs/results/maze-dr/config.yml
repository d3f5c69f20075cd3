# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 100 --workers 2 --dr --out docs/results/maze-dr
maze:
  seed: 2000
  methods: [c1, af-local, mpf-local, af-learning, mpf-learning, c1+]
  goals: 100
  runs: []
  dr: true
  workers: 2
  max_steps: null
