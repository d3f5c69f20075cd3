"""Trained policies shipped with the package (see :mod:`snake.control.registry`)."""
