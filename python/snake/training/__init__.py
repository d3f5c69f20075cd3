"""Training recipes of the snake controllers, above :mod:`snake.learning` and :mod:`snake.control`.

Submodules
----------
train_tasks
    The recipes of C1, R2 (AF-/MPF-learning) and C1+ (``snake train``).
warm_start
    Behaviour-cloning warm starts: C1 from a steering teacher, R2 from the local reflex.
ship
    Copy a trained run into ``snake/policies`` with its metadata and settings.
evaluate
    Success rate, time to goal and failures of the controllers (``snake eval``).

Importing this package imports neither torch nor stable-baselines3.
"""
