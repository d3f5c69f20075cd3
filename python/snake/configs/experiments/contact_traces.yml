# snake experiment contact-traces: per-link N, p, z of one escape run per method (section 4).
contact-traces:
  seed: 0                  # escape pocket and controller
  methods: [af-local, mpf-local, af-learning, mpf-learning, c1+, c1]
  c: 0.5                   # free-response input c of the CPG
  max_steps: null          # control steps; null = the task's 120 s (or until the goal)
  every: 5                 # CSV decimation (5 = 10 Hz)
  quick:
    max_steps: 150
    every: 1
