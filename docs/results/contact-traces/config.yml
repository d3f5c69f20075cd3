# snake experiment contact-traces: effective settings of this run
# argv: snake experiment contact-traces --out docs/results/contact-traces
contact-traces:
  seed: 0
  methods: [af-local, mpf-local, af-learning, mpf-learning, c1+, c1]
  c: 0.5
  max_steps: null
  every: 5
