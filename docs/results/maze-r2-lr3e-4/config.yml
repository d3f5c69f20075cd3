# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 200 --workers 2 --methods af-learning --run af-learning=runs/r2_af_lr3e-4_seed0/checkpoints/ckpt_000000200192.zip --run af-learning=runs/r2_af_lr3e-4_seed1/checkpoints/ckpt_000000200192.zip --run af-learning=runs/r2_af_lr3e-4_seed2/checkpoints/ckpt_000000200192.zip --out docs/results/maze-r2-lr3e-4
maze:
  seed: 2000
  methods: [af-learning]
  goals: 200
  runs: [af-learning=runs/r2_af_lr3e-4_seed0/checkpoints/ckpt_000000200192.zip, af-learning=runs/r2_af_lr3e-4_seed1/checkpoints/ckpt_000000200192.zip,
    af-learning=runs/r2_af_lr3e-4_seed2/checkpoints/ckpt_000000200192.zip]
  dr: false
  workers: 2
  max_steps: null
