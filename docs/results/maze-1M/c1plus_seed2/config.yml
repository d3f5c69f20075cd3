# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 200 --workers 1 --methods c1+ --run c1+=c1plus_seed2/checkpoints/ckpt_000001001472.zip --out maze_c1plus_seed2
maze:
  seed: 2000
  methods: [c1+]
  goals: 200
  runs: [c1+=c1plus_seed2/checkpoints/ckpt_000001001472.zip]
  dr: false
  workers: 1
  max_steps: null
