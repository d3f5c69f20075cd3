# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 200 --workers 1 --methods af-learning mpf-learning --run af-learning=r2_af_seed0/checkpoints/ckpt_000001001472.zip --run mpf-learning=r2_mpf_seed0/checkpoints/ckpt_000001001472.zip --out maze_r2_seed0
maze:
  seed: 2000
  methods: [af-learning, mpf-learning]
  goals: 200
  runs: [af-learning=r2_af_seed0/checkpoints/ckpt_000001001472.zip, mpf-learning=r2_mpf_seed0/checkpoints/ckpt_000001001472.zip]
  dr: false
  workers: 1
  max_steps: null
