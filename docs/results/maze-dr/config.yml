# snake experiment maze: effective settings of this run
# argv: snake experiment maze --seed 2000 --goals 200 --workers 2 --dr --run af-learning=python/snake/policies/r2_af.safetensors --run af-learning=runs/r2_af_seed1/checkpoints/ckpt_000000200704.zip --run af-learning=runs/r2_af_seed2/checkpoints/ckpt_000000200704.zip --run mpf-learning=python/snake/policies/r2_mpf.safetensors --run mpf-learning=runs/r2_mpf_seed1/checkpoints/ckpt_000000200704.zip --run mpf-learning=runs/r2_mpf_seed2/checkpoints/ckpt_000000200704.zip --run c1+=python/snake/policies/c1plus.safetensors --run c1+=runs/c1plus_seed1/checkpoints/ckpt_000000061440.zip --run c1+=runs/c1plus_seed2/checkpoints/ckpt_000000061440.zip --out docs/results/maze-dr
maze:
  seed: 2000
  methods: [c1, af-local, mpf-local, af-learning, mpf-learning, c1+]
  goals: 200
  runs: [af-learning=python/snake/policies/r2_af.safetensors, af-learning=runs/r2_af_seed1/checkpoints/ckpt_000000200704.zip,
    af-learning=runs/r2_af_seed2/checkpoints/ckpt_000000200704.zip, mpf-learning=python/snake/policies/r2_mpf.safetensors,
    mpf-learning=runs/r2_mpf_seed1/checkpoints/ckpt_000000200704.zip, mpf-learning=runs/r2_mpf_seed2/checkpoints/ckpt_000000200704.zip,
    c1+=python/snake/policies/c1plus.safetensors, c1+=runs/c1plus_seed1/checkpoints/ckpt_000000061440.zip,
    c1+=runs/c1plus_seed2/checkpoints/ckpt_000000061440.zip]
  dr: true
  workers: 2
  max_steps: null
