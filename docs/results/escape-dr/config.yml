# snake experiment escape: effective settings of this run
# argv: snake experiment escape --dr --out docs/results/escape-dr
escape:
  seed: 0
  methods: [af-local, mpf-local, af-learning, mpf-learning, c1+, c1]
  c_values: [0.2, 0.5]
  trials: 5
  max_steps: null
  dr: true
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
