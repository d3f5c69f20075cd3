# snake experiment bias: Proposition 1, output bias vs tonic and feedback bias (section 8).
bias:
  seed: 0                  # unused: the duty grid is deterministic
  c: null                  # free-response input c; null = Table I
  duties: 5                # grid points per axis over duty 0.3 .. 0.7
  duration: 60.0           # simulated time of each grid point [s]
  transient: 20.0          # start-up time left out of the averages [s]
  quick:
    duties: 3
    duration: 40.0
    transient: 15.0
