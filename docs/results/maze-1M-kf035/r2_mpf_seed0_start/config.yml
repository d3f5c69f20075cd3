# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 200 --workers 1 --methods mpf-learning --run mpf-learning=runs/r2_mpf_seed0/checkpoints/ckpt_000000000000.zip --out docs/results/maze-1M-kf035/r2_mpf_seed0_start
maze:
  seed: 2000
  methods: [mpf-learning]
  goals: 200
  runs: [mpf-learning=runs/r2_mpf_seed0/checkpoints/ckpt_000000000000.zip]
  dr: false
  workers: 1
  max_steps: null
