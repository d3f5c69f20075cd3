"""Calibration of the tactile sensors from load-cell data (run by ``snake calibrate``)."""

from snake.calibration.fit import calibrate
from snake.calibration.metrics import heldout_metrics, hysteresis
from snake.calibration.samples import SensorSamples, parse_sensor_ids, read_samples

__all__ = [
    "SensorSamples",
    "calibrate",
    "heldout_metrics",
    "hysteresis",
    "parse_sensor_ids",
    "read_samples",
]
