# snake experiment escape: effective settings of this run
# argv: snake experiment escape --dr --out docs/results/escape-dr
escape:
  seed: 0
  methods: [af-local, mpf-local, af-learning, mpf-learning, c1+, c1]
  c_values: [0.2, 0.5]
  trials: 5
  max_steps: null
  dr: true
