# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 300 --workers 2 --methods c1 af-local mpf-local af-learning mpf-learning --run af-learning=shipped/seed0/r2_af.safetensors ... (see README)
maze:
  seed: 2000
  methods: [c1, af-local, mpf-local, af-learning, mpf-learning]
  goals: 300
  runs: [af-learning=shipped/seed0/r2_af.safetensors, mpf-learning=shipped/seed0/r2_mpf.safetensors,
    af-learning=shipped/seed1/r2_af.safetensors, mpf-learning=shipped/seed1/r2_mpf.safetensors,
    af-learning=shipped/seed2/r2_af.safetensors, mpf-learning=shipped/seed2/r2_mpf.safetensors]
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
