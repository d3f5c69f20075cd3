# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 200 --workers 1 --methods af-learning --run af-learning=runs/r2_af_seed2/checkpoints/ckpt_000000000000.zip --out docs/results/maze-1M-kf035/r2_af_seed2_start
maze:
  seed: 2000
  methods: [af-learning]
  goals: 200
  runs: [af-learning=runs/r2_af_seed2/checkpoints/ckpt_000000000000.zip]
  dr: false
  workers: 1
  max_steps: null
