# snake experiment waypoints: effective settings of this run
# argv: snake experiment waypoints --methods c1 af-learning mpf-learning c1+ --run af-learning=python/snake/policies/r2_af.safetensors --run af-learning=runs/r2_af_seed1/checkpoints/ckpt_000000200704.zip --run af-learning=runs/r2_af_seed2/checkpoints/ckpt_000000200704.zip --run mpf-learning=python/snake/policies/r2_mpf.safetensors --run mpf-learning=runs/r2_mpf_seed1/checkpoints/ckpt_000000200704.zip --run mpf-learning=runs/r2_mpf_seed2/checkpoints/ckpt_000000200704.zip --run c1+=python/snake/policies/c1plus.safetensors --run c1+=runs/c1plus_seed1/checkpoints/ckpt_000000061440.zip --run c1+=runs/c1plus_seed2/checkpoints/ckpt_000000061440.zip --seed 6100 --trials 100 --workers 2 --dr --out docs/results/waypoints-replication-seeds-dr
waypoints:
  seed: 6100
  methods: [c1, af-learning, mpf-learning, c1+]
  tasks: [square, triangle]
  size: 1.0
  c: 0.5
  max_steps: null
  cans: dense
  trials: 100
  workers: 2
  dr: true
  runs: [af-learning=python/snake/policies/r2_af.safetensors, af-learning=runs/r2_af_seed1/checkpoints/ckpt_000000200704.zip,
    af-learning=runs/r2_af_seed2/checkpoints/ckpt_000000200704.zip, mpf-learning=python/snake/policies/r2_mpf.safetensors,
    mpf-learning=runs/r2_mpf_seed1/checkpoints/ckpt_000000200704.zip, mpf-learning=runs/r2_mpf_seed2/checkpoints/ckpt_000000200704.zip,
    c1+=python/snake/policies/c1plus.safetensors, c1+=runs/c1plus_seed1/checkpoints/ckpt_000000061440.zip,
    c1+=runs/c1plus_seed2/checkpoints/ckpt_000000061440.zip]
