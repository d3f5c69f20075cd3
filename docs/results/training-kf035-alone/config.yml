# snake experiment training: effective settings of this run
# argv: snake experiment training --runs-root runs/alone --out docs/results/training-kf035-alone
training:
  seed: 0
  runs_root: runs/alone
  runs: []
  eval_episodes: 3
