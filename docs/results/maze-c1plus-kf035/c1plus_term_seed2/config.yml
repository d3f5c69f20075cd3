# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 100 --workers 2 --methods c1+ --run c1+=runs/c1plus_term_seed2/checkpoints/ckpt_000000204800.zip --out docs/results/maze-c1plus-kf035/c1plus_term_seed2
maze:
  seed: 2000
  methods: [c1+]
  goals: 100
  runs: [c1+=runs/c1plus_term_seed2/checkpoints/ckpt_000000204800.zip]
  dr: false
  workers: 2
  max_steps: null
