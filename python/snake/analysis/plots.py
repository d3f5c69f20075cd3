"""PNG figures of the CPG analyses.

Every function builds a :class:`matplotlib.figure.Figure` directly (no
pyplot, so no global backend state and no display needed), writes it to
``path`` and returns the path.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from snake.analysis.activating_feedback import StallResult
from snake.analysis.proposition1 import Proposition1Result
from snake.analysis.reflex_cases import ReflexOutcome
from snake.analysis.remark1 import Remark1Result

_FORM_COLOURS = {"af": "tab:blue", "mpf": "tab:red", "free": "0.6"}


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def _shade(ax, t: np.ndarray, active: np.ndarray, colour: str = "tab:orange") -> None:
    """Shade the time spans where ``active`` is True."""
    m = np.concatenate(([False], active, [False]))
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    for start, end in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(t[start], t[end - 1], color=colour, alpha=0.15, lw=0)


def write_remark1_figure(result: Remark1Result, path: str | Path) -> Path:
    """AF versus MPF output under the same contact pulses (paper Fig. af_mpf_cp).

    Parameters
    ----------
    result : Remark1Result
        Output of :func:`snake.analysis.run_remark1`.
    path : str or pathlib.Path
        PNG file to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(10, 6.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    t = result.t
    active = (result.p_e + result.p_f) > 0
    axes[0].plot(t, result.p_e, color="tab:orange", label="$p^e$")
    axes[0].plot(t, result.p_f, color="tab:green", label="$p^f$")
    axes[0].set_ylabel("feedback p")
    axes[0].legend(loc="upper right")
    for ax, form in zip(axes[1:], ("af", "mpf"), strict=True):
        m = result.metrics[form]
        _shade(ax, t, active)
        ax.plot(t, result.z["free"], color=_FORM_COLOURS["free"], lw=0.8, label="no feedback")
        ax.plot(t, result.z[form], color=_FORM_COLOURS[form], label=form.upper())
        ax.set_ylabel("z")
        ax.set_title(
            f"{form.upper()}: mean overshoot {m.mean_overshoot:.2f}, mean recovery delay "
            f"{m.mean_recovery_delay:.2f} s ({m.n_recovered}/{m.n_pulses} recovered)",
            fontsize=9,
        )
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    return _save(fig, path)


def write_proposition1_figure(result: Proposition1Result, path: str | Path) -> Path:
    """Measured bias(z) against Proposition 1's fit and formula.

    Parameters
    ----------
    result : Proposition1Result
        Output of :func:`snake.analysis.run_proposition1`.
    path : str or pathlib.Path
        PNG file to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax_p, ax_fit = fig.subplots(1, 2)
    ok = np.isfinite(result.bias_z)
    sc = ax_p.scatter(
        result.bias_p[ok], result.bias_z[ok], c=result.bias_u[ok], cmap="viridis", s=25
    )
    fig.colorbar(sc, ax=ax_p, label="bias(u)")
    bp = np.linspace(np.nanmin(result.bias_p), np.nanmax(result.bias_p), 10)
    ax_p.plot(bp, result.fit_p * bp + result.fit_0, "k-", label=f"fit slope {result.fit_p:.3f}")
    ax_p.plot(bp, result.theory_p * bp, "k--", label=f"b/(b-a+2) = {result.theory_p:.3f}")
    ax_p.set_xlabel("bias(p)")
    ax_p.set_ylabel("bias(z)")
    ax_p.legend(fontsize=8)
    pred_fit = result.fit_u * result.bias_u + result.fit_p * result.bias_p + result.fit_0
    pred_th = result.theory_u * result.bias_u + result.theory_p * result.bias_p
    ax_fit.scatter(pred_fit[ok], result.bias_z[ok], s=20, label=f"fit, R²={result.r_squared:.4f}")
    ax_fit.scatter(pred_th[ok], result.bias_z[ok], s=20, marker="x", label="Proposition 1")
    lim = np.nanmax(np.abs(np.concatenate([pred_th[ok], result.bias_z[ok]])))
    ax_fit.plot([-lim, lim], [-lim, lim], color="0.5", lw=0.8)
    ax_fit.set_xlabel("predicted bias(z)")
    ax_fit.set_ylabel("measured bias(z)")
    ax_fit.set_title(
        f"fit u {result.fit_u:.3f} (theory {result.theory_u:.3f}), "
        f"p {result.fit_p:.3f} (theory {result.theory_p:.3f}); K_n={result.kn:.3f}",
        fontsize=8,
    )
    ax_fit.legend(fontsize=8)
    return _save(fig, path)


def write_activating_feedback_figure(results: Sequence[StallResult], path: str | Path) -> Path:
    """Inhibiting versus activating AF feedback under contact, one row per result.

    Parameters
    ----------
    results : sequence of StallResult
        Outputs of :func:`snake.analysis.run_activating_feedback`.
    path : str or pathlib.Path
        PNG file to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(10, 2.8 * len(results)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(results), 1, squeeze=False)[:, 0])
    for ax, res in zip(axes, results, strict=True):
        _shade(ax, res.t, res.contact > 0)
        _shade(ax, res.t, res.silent["activating"], colour="tab:red")
        ax.plot(res.t, res.z["inhibiting"], color="tab:blue", label="inhibiting (AF: -p in dy/dt)")
        ax.plot(res.t, res.z["activating"], color="tab:red", label="activating (+p in dy/dt)")
        ax.set_ylabel("z")
        ax.set_title(
            f"contact on {res.sides}, K_f={res.kf:g}: stall inhibiting "
            f"{res.stall_time['inhibiting']:.2f} s, "
            f"activating {res.stall_time['activating']:.2f} s",
            fontsize=9,
        )
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    return _save(fig, path)


def write_reflex_cases_figure(outcomes: Sequence[ReflexOutcome], path: str | Path) -> Path:
    """Mean output and oscillation amplitude of the tested link, per reflex case.

    Parameters
    ----------
    outcomes : sequence of ReflexOutcome
        Output of :func:`snake.analysis.run_reflex_cases`.
    path : str or pathlib.Path
        PNG file to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig = Figure(figsize=(9, 0.3 * len(outcomes) + 1.5), layout="constrained")
    ax = fig.subplots()
    y = np.arange(len(outcomes))
    colours = ["tab:purple" if o.observed_case == "II" else "tab:cyan" for o in outcomes]
    ax.barh(y, [o.mean_z for o in outcomes], color=colours, label="mean z")
    ax.scatter([o.amplitude for o in outcomes], y, color="k", marker="|", s=80, label="amplitude")
    ax.set_yticks(y, [f"{o.case.name} [{o.observed_case}]" for o in outcomes], fontsize=7)
    ax.invert_yaxis()
    ax.axvline(0.0, color="0.4", lw=0.8)
    ax.set_xlabel("link output z (held reflex feedback, AF network)")
    ax.legend(fontsize=8)
    return _save(fig, path)


def write_network_figure(
    t: np.ndarray,
    z: Mapping[str, np.ndarray],
    p: np.ndarray,
    path: str | Path,
) -> Path:
    """Link outputs of several feedback forms and the per-link feedback.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s].
    z : mapping of str to numpy.ndarray
        Link outputs per form label, each shape (n, n_links).
    p : numpy.ndarray
        Feedback ``p_e - p_f`` per link, shape (n, n_links).
    path : str or pathlib.Path
        PNG file to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    n_links = p.shape[1]
    fig = Figure(figsize=(11, 1.9 * (len(z) + 1) + 0.5), layout="constrained")
    axes = fig.subplots(len(z) + 1, 1, sharex=True)
    offsets = 2.0 * np.arange(n_links)
    for ax, (label, zs) in zip(axes, z.items(), strict=False):
        for i in range(n_links):
            ax.plot(t, zs[:, i] - offsets[i], lw=0.9, label=f"L{i + 1}")
        ax.set_ylabel(f"{label.upper()}: z (L1 top)")
        ax.set_yticks(-offsets, [f"L{i + 1}" for i in range(n_links)])
    for i in range(n_links):
        axes[-1].plot(t, p[:, i] - offsets[i], lw=0.9)
    axes[-1].set_yticks(-offsets, [f"L{i + 1}" for i in range(n_links)])
    axes[-1].set_ylabel("$p^e - p^f$")
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(loc="upper right", ncol=n_links, fontsize=8)
    return _save(fig, path)
