"""Training configs shipped with the package: one YAML file per recipe (see docs/configs.md).

``c1.yml``, ``r2.yml`` and ``c1plus.yml`` hold, in the rl-baselines3-zoo style, one
top-level entry per recipe (``c1``, ``r2``, ``c1+``) with the env, the run length and
the PPOC hyperparameters; :mod:`snake.training.configs` reads and checks them.
"""
