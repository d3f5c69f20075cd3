# snake experiment stability: blow-up scan of the simulator over tasks, physics and methods
# (docs/sim.md, "Contact"). Seeds 50000+ are used by no other result.
stability:
  seed: 50000              # trial k of every (task, physics, method) uses seed `seed + k`
  methods: [c1, af-local, mpf-local, af-learning, mpf-learning, c1+]
  tasks: [maze, escape, square, triangle]
  physics: [nominal, dr]   # nominal constants and a Table II draw per trial
  trials: 210              # per task, physics and method: 4 x 2 x 6 x 210 = 10,080 trials
  seconds: 10.0            # cap on a trial's simulated time [s]; null = the task's limit
  speed_limit: 2.0         # a rigid body faster than this [m/s] is a blow-up
  contact: compliant       # compliant: the model; rigid: PyBullet's rigid contact (before)
  workers: 2               # parallel worker processes
  quick:                   # --quick: a smoke test (1 trial of 2 s per cell), no result
    trials: 1
    seconds: 2.0
    workers: 1
