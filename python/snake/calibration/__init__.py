"""Calibration of the tactile sensors from load-cell data (``snake calibrate``)."""

from snake.calibration.command import add_parser, calibrate
from snake.calibration.metrics import heldout_metrics, hysteresis
from snake.calibration.samples import SensorSamples, parse_sensor_ids, read_samples

__all__ = [
    "SensorSamples",
    "add_parser",
    "calibrate",
    "heldout_metrics",
    "hysteresis",
    "parse_sensor_ids",
    "read_samples",
]
