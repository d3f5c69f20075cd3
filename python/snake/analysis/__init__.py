"""Analyses of the Matsuoka CPG with sensory feedback (paper section IV, appendices).

Each module reproduces one claim of the paper with the compiled CPG core:

* :mod:`~snake.analysis.remark1`: overshoot and recovery delay, AF vs MPF;
* :mod:`~snake.analysis.proposition1`: output bias versus tonic/feedback bias;
* :mod:`~snake.analysis.activating_feedback`: Appendix B, activating feedback stalls;
* :mod:`~snake.analysis.reflex_cases`: local reflex Case I / Case II per link;
* :mod:`~snake.analysis.signals`: pulse trains, square waves, measurements;
* :mod:`~snake.analysis.plots`: PNG figures of the above.
"""

from snake.analysis.activating_feedback import StallResult, run_activating_feedback
from snake.analysis.plots import (
    write_activating_feedback_figure,
    write_network_figure,
    write_proposition1_figure,
    write_reflex_cases_figure,
    write_remark1_figure,
)
from snake.analysis.proposition1 import (
    Proposition1Result,
    harmonic_kn,
    m_coefficient,
    run_proposition1,
    theoretical_coefficients,
)
from snake.analysis.reflex_cases import (
    REFLEX_CASES,
    ReflexCase,
    ReflexOutcome,
    classify,
    run_reflex_cases,
)
from snake.analysis.remark1 import (
    PulseMetrics,
    Remark1Result,
    measure_pulse_responses,
    plateau_values,
    pulse_intervals,
    run_remark1,
    settled_levels,
)
from snake.analysis.signals import (
    oscillation_amplitude,
    oscillation_period,
    smooth_pulse_train,
    square_wave,
    time_grid,
    upward_zero_crossings,
)

__all__ = [
    "REFLEX_CASES",
    "Proposition1Result",
    "PulseMetrics",
    "ReflexCase",
    "ReflexOutcome",
    "Remark1Result",
    "StallResult",
    "classify",
    "harmonic_kn",
    "m_coefficient",
    "measure_pulse_responses",
    "oscillation_amplitude",
    "oscillation_period",
    "plateau_values",
    "pulse_intervals",
    "run_activating_feedback",
    "run_proposition1",
    "run_reflex_cases",
    "run_remark1",
    "settled_levels",
    "smooth_pulse_train",
    "square_wave",
    "theoretical_coefficients",
    "time_grid",
    "upward_zero_crossings",
    "write_activating_feedback_figure",
    "write_network_figure",
    "write_proposition1_figure",
    "write_reflex_cases_figure",
    "write_remark1_figure",
]
