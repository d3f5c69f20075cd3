"""Configs shipped with the package: one YAML file per recipe and per experiment (docs/configs.md).

``c1.yml``, ``r2.yml`` and ``c1plus.yml`` hold, in the rl-baselines3-zoo style, one
top-level entry per training recipe (``c1``, ``r2``, ``c1+``) with the env, the run length
and the PPOC hyperparameters; :mod:`snake.training.configs` reads and checks them.
``experiments/<name>.yml`` hold the settings of each ``snake experiment`` (with their
``--quick`` values); :mod:`snake.experiments.config` reads and checks them.
"""
