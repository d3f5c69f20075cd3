# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 200 --workers 2 --methods af-learning --run af-learning=runs/r2_af_scratch_term_seed0/checkpoints/ckpt_000000204800.zip --run af-learning=runs/r2_af_scratch_term_seed1/checkpoints/ckpt_000000204800.zip --run af-learning=runs/r2_af_scratch_term_seed2/checkpoints/ckpt_000000204800.zip --out docs/results/maze-r2-learning-kf035/r2_af_scratch_term_000000204800
maze:
  seed: 2000
  methods: [af-learning]
  goals: 200
  runs: [af-learning=runs/r2_af_scratch_term_seed0/checkpoints/ckpt_000000204800.zip,
    af-learning=runs/r2_af_scratch_term_seed1/checkpoints/ckpt_000000204800.zip, af-learning=runs/r2_af_scratch_term_seed2/checkpoints/ckpt_000000204800.zip]
  dr: false
  workers: 2
  max_steps: null
