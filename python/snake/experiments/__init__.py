"""The paper's evaluation as commands: ``snake experiment <name>``.

==================  ====================================================  =====================
name                reproduces                                            module
==================  ====================================================  =====================
``maze``            maze success per method, Wilson intervals, seeds      :mod:`.maze`
``escape``          escaping task, finishing time per method and c        :mod:`.escape`
``waypoints``       square / triangle targets in a dense can array        :mod:`.waypoints`
``training``        training score curves of the five methods             :mod:`.training`
``af-vs-mpf``       Remark 1: AF vs MPF response to contact pulses        :mod:`.af_vs_mpf`
``bias``            Proposition 1: bias(z) vs bias(u), bias(p)            :mod:`.bias`
``contact-traces``  per-link N, p, z of one escape run per method         :mod:`.contact_traces`
``headroom``        C1 alone, fixed feedback rules, their per-goal oracle  :mod:`.headroom`
``stability``       blow-up scan: every task, method and physics          :mod:`.stability`
``feedback-scale``  the local reflex per feedback gain: the scale choice  :mod:`.feedback_scale`
``summary``         the paper's claims table (docs/results.md)            :mod:`.summary`
==================  ====================================================  =====================

Every experiment takes ``--quick`` (a run of a few seconds), ``--seed`` and ``--out``
(default ``out/experiments/<name>``) and is deterministic for a seed on one machine. Its
settings come from ``snake/configs/experiments/<name>.yml``, with ``--config FILE``,
``--set key=value`` and ``--print-config`` (:mod:`.config`); each run writes the effective
ones to ``<out>/config.yml``. The command line (one registration for all of them) is
:mod:`snake.commands.experiment`. Shared code
(controllers, task envs, episodes, CSV) is in :mod:`.runner`. Results and the
comparison with the paper: ``docs/results.md``.
"""

from __future__ import annotations

__all__ = ["EXPERIMENTS", "REPORTS"]

#: Sub-command name -> module (under ``snake.experiments``).
EXPERIMENTS = {
    "maze": "maze",
    "escape": "escape",
    "waypoints": "waypoints",
    "training": "training",
    "af-vs-mpf": "af_vs_mpf",
    "bias": "bias",
    "contact-traces": "contact_traces",
    "headroom": "headroom",
    "stability": "stability",
    "feedback-scale": "feedback_scale",
}
#: Sub-commands that read result files instead of running an experiment (no settings file).
REPORTS = {"summary": "summary"}
