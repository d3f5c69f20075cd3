# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 100 --workers 2 --methods mpf-learning --run mpf-learning=runs/r2_mpf_mask_seed0/checkpoints/ckpt_000000200704.zip --run mpf-learning=runs/r2_mpf_mask_seed1/checkpoints/ckpt_000000200704.zip --run mpf-learning=runs/r2_mpf_mask_seed2/checkpoints/ckpt_000000200704.zip --out docs/results/maze-r2-learning-kf035/r2_mpf_mask
maze:
  seed: 2000
  methods: [mpf-learning]
  goals: 100
  runs: [mpf-learning=runs/r2_mpf_mask_seed0/checkpoints/ckpt_000000200704.zip, mpf-learning=runs/r2_mpf_mask_seed1/checkpoints/ckpt_000000200704.zip,
    mpf-learning=runs/r2_mpf_mask_seed2/checkpoints/ckpt_000000200704.zip]
  dr: false
  workers: 2
  max_steps: null
