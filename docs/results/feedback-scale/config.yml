# snake experiment feedback-scale: effective settings of this run
# argv: snake experiment feedback-scale --workers 2 --out docs/results/feedback-scale
feedback-scale:
  seed: 1000000000
  goals: 50
  levels: [0, 2, 4]
  gains: [0.1, 0.2, 0.5, 1.0]
  c1: null
  dr: false
  workers: 2
  max_steps: null
host:
  cpu: AMD EPYC
  cpu_flags:
  - fma
  - avx
  - avx2
  - avx512f
  machine: x86_64
  libc: glibc 2.36
  python: 3.11.7
  packages:
    soft-snake-cpg: 0.1.0
    pybullet: 3.2.7
    numpy: 2.4.6
    torch: 2.13.0+cpu
    stable-baselines3: 2.9.2
  portable_math: false
