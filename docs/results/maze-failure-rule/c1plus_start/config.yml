# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 100 --workers 2 --methods c1+ c1 --run c1+=runs/c1plus_start_seed0/checkpoints/ckpt_000000000000.zip --out maze_c1plus_start
maze:
  seed: 2000
  methods: [c1+, c1]
  goals: 100
  runs: [c1+=runs/c1plus_start_seed0/checkpoints/ckpt_000000000000.zip]
  dr: false
  workers: 2
  max_steps: null
