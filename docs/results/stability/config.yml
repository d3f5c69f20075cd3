# snake experiment stability: effective settings of this run
# run at commit b276fe5 from a clean worktree (before config.yml recorded the host): AMD EPYC
# (fma avx avx2 avx512f), glibc 2.36, Python 3.11.7, numpy 2.4.6, pybullet 3.2.7, torch 2.13.0+cpu
# argv: snake experiment stability --out docs/results/stability
stability:
  seed: 50000
  methods: [c1, af-local, mpf-local, af-learning, mpf-learning, c1+]
  tasks: [maze, escape, square, triangle]
  physics: [nominal, dr]
  trials: 210
  seconds: 10.0
  speed_limit: 2.0
  contact: compliant
  workers: 2
