# snake experiment training: effective settings of this run
# argv: snake experiment training --runs-root runs --out docs/results/training
training:
  seed: 0
  runs_root: runs
  runs: []
  eval_episodes: 3
