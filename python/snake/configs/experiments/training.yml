# snake experiment training: training score curves of the learned methods (section 6).
training:
  seed: 0                  # evaluation episodes (and the --quick trainings: seed, seed + 1)
  runs_root: runs          # directory holding <method>_seed<k> run directories
  runs: []                 # METHOD=DIR run directories instead of those under runs_root
  eval_episodes: 3         # evaluation episodes of the local methods
  quick:
    eval_episodes: 1
