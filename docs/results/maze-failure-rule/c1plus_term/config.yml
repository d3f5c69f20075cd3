# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 100 --workers 2 --methods c1+ --run c1+=runs/c1plus_term_seed0/checkpoints/ckpt_000000200704.zip --run c1+=runs/c1plus_term_seed1/checkpoints/ckpt_000000200704.zip --run c1+=runs/c1plus_term_seed2/checkpoints/ckpt_000000200704.zip --out maze_c1plus_term
maze:
  seed: 2000
  methods: [c1+]
  goals: 100
  runs: [c1+=runs/c1plus_term_seed0/checkpoints/ckpt_000000200704.zip, c1+=runs/c1plus_term_seed1/checkpoints/ckpt_000000200704.zip,
    c1+=runs/c1plus_term_seed2/checkpoints/ckpt_000000200704.zip]
  dr: false
  workers: 2
  max_steps: null
