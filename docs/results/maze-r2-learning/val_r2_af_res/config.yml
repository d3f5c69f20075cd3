# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 3000 --goals 100 --workers 2 --methods af-learning --run af-learning=runs/r2_af_res_seed0/checkpoints/ckpt_000000200704.zip --run af-learning=runs/r2_af_res_seed1/checkpoints/ckpt_000000200704.zip --run af-learning=runs/r2_af_res_seed2/checkpoints/ckpt_000000200704.zip --out val_r2_af_res
maze:
  seed: 3000
  methods: [af-learning]
  goals: 100
  runs: [af-learning=runs/r2_af_res_seed0/checkpoints/ckpt_000000200704.zip, af-learning=runs/r2_af_res_seed1/checkpoints/ckpt_000000200704.zip,
    af-learning=runs/r2_af_res_seed2/checkpoints/ckpt_000000200704.zip]
  dr: false
  workers: 2
  max_steps: null
