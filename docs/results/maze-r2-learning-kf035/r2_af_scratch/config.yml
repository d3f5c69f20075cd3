# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 100 --workers 2 --methods af-learning --run af-learning=runs/r2_af_scratch_seed0/checkpoints/ckpt_000000200704.zip --run af-learning=runs/r2_af_scratch_seed1/checkpoints/ckpt_000000200704.zip --run af-learning=runs/r2_af_scratch_seed2/checkpoints/ckpt_000000200704.zip --out docs/results/maze-r2-learning-kf035/r2_af_scratch
maze:
  seed: 2000
  methods: [af-learning]
  goals: 100
  runs: [af-learning=runs/r2_af_scratch_seed0/checkpoints/ckpt_000000200704.zip, af-learning=runs/r2_af_scratch_seed1/checkpoints/ckpt_000000200704.zip,
    af-learning=runs/r2_af_scratch_seed2/checkpoints/ckpt_000000200704.zip]
  dr: false
  workers: 2
  max_steps: null
