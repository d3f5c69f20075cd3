# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 3000 --goals 100 --workers 2 --methods mpf-learning --run mpf-learning=runs/r2_mpf_res_seed0/checkpoints/ckpt_000000200704.zip --run mpf-learning=runs/r2_mpf_res_seed1/checkpoints/ckpt_000000200704.zip --run mpf-learning=runs/r2_mpf_res_seed2/checkpoints/ckpt_000000200704.zip --out val_r2_mpf_res
maze:
  seed: 3000
  methods: [mpf-learning]
  goals: 100
  runs: [mpf-learning=runs/r2_mpf_res_seed0/checkpoints/ckpt_000000200704.zip, mpf-learning=runs/r2_mpf_res_seed1/checkpoints/ckpt_000000200704.zip,
    mpf-learning=runs/r2_mpf_res_seed2/checkpoints/ckpt_000000200704.zip]
  dr: false
  workers: 2
  max_steps: null
