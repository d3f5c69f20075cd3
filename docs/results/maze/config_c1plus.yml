# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 300 --workers 1 --methods c1+ --out maze-c1plus
maze:
  seed: 2000
  methods: [c1+]
  goals: 300
  runs: []
  dr: false
  workers: 1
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
