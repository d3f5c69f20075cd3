"""``snake demo``: AF versus MPF feedback in the 4-link CPG network under contact.

(``snake demo`` without ``--cpg`` runs the maze demo of the shipped AF-local controller,
:mod:`snake.control.maze_demo`; this module's CPG demo is ``snake demo --cpg``.)

A seeded sequence of contact events (random bodies, sides and forces, smooth
0.1 s edges) is turned into tactile sensor readings, normalized, combined into
the contact vector ``N`` and mapped to per-link feedback ``p_e``, ``p_f`` by
the local reflex, exactly as on the robot. The same feedback drives a 4-link
AF network and a 4-link MPF network (Table I parameters, constant tonic input
``u_e = u_f = 0.5``); a network without feedback gives the free reference.
Overshoot and recovery delay are measured per link and contact as defined in
:mod:`snake.analysis.remark1`.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

import snake
from snake.analysis.plots import write_network_figure
from snake.analysis.remark1 import (
    FORMS,
    measure_pulse_responses,
    plateau_values,
    pulse_intervals,
    settled_levels,
)
from snake.analysis.signals import (
    oscillation_amplitude,
    oscillation_period,
    random_pulse_onsets,
    smooth_pulse_train,
    time_grid,
    windowed_amplitude_and_mean,
)
from snake.argtypes import nonnegative_int, number, output_dir
from snake.commands.evaluate import add_view_arguments

log = logging.getLogger(__name__)

#: Tonic input of both neurons of every link.
TONIC_INPUT = 0.5
#: Gain of the force normalization sigma(F) = tanh(a |F| / 2) [1/N].
FORCE_GAIN = 1.0
#: Start-up time excluded from the free-oscillation reference [s].
TRANSIENT = 4.0


def contact_sequence(
    t: np.ndarray, rng: np.random.Generator, width: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded contact events as normalized left/right sensor readings.

    Events last ``width`` seconds, start 4 s in and are separated by 8-12 s of
    free motion (long enough for the oscillation to recover in between).
    Each touches one or two random bodies on a random side with a force of
    0.5-3 N, normalized by :func:`snake.normalize_force`.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s].
    rng : numpy.random.Generator
        Random source.
    width : float
        Event duration [s].

    Returns
    -------
    left, right : numpy.ndarray
        Normalized sensor readings, shape (n, 6), ordered [B1 sensor 1, B1
        sensor 2, B2, B3, B4, B5].
    onsets : numpy.ndarray
        Event start times, shape (k,) [s].
    """
    onsets = random_pulse_onsets(rng, float(t[-1]), width, 8.0, 12.0, start=TRANSIENT)
    force = {side: np.zeros((t.size, snake.SENSORS_PER_SIDE)) for side in ("L", "R")}
    for onset in onsets:
        bodies = rng.choice(snake.NUM_BODIES, size=rng.integers(1, 3), replace=False)
        for body in bodies:
            side = "L" if rng.random() < 0.5 else "R"
            # Body 1 (head) carries sensors 0 and 1; body k > 1 carries sensor k.
            sensor = int(rng.integers(0, 2)) if body == 0 else body + 1
            envelope = smooth_pulse_train(t, [onset], width, 1.0, rise=0.1)
            force[side][:, sensor] += rng.uniform(0.5, 3.0) * envelope
    left = snake.normalize_force(force["L"], FORCE_GAIN)
    right = snake.normalize_force(force["R"], FORCE_GAIN)
    return left, right, onsets


def between_contacts_amplitude(
    z: np.ndarray, contact: np.ndarray, window: int, valid: np.ndarray
) -> float:
    """Median oscillation amplitude over contact-free windows of one period.

    Parameters
    ----------
    z : numpy.ndarray
        Link output, shape (n,).
    contact : numpy.ndarray
        True where any link receives feedback, shape (n,).
    window : int
        Window length (one free period) in samples.
    valid : numpy.ndarray
        True for samples after the start-up transient, shape (n,).

    Returns
    -------
    float
        Median half peak-to-peak of ``z`` over windows with no contact and no
        transient sample; ``nan`` if there is no such window.
    """
    amp, _ = windowed_amplitude_and_mean(z, window)
    bad, _ = windowed_amplitude_and_mean((contact | ~valid).astype(float), window)
    clean = bad == 0
    return float(np.median(amp[clean])) if clean.any() else float("nan")


def run_demo(
    out_dir: str | Path,
    duration: float = 60.0,
    dt: float = 0.01,
    c: float = 0.5,
    seed: int = 0,
) -> dict:
    """Simulate AF and MPF networks under one contact sequence; write the figure.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Output directory (created); receives ``demo_cpg.png``.
    duration, dt : float
        Simulated time and step [s].
    c : float
        Free-response tonic input of the oscillators.
    seed : int
        Seed of the contact sequence.

    Returns
    -------
    dict
        ``png`` (path), ``n_events``, ``free_amplitude`` (per link, list),
        ``free_period_s`` and, per form (``"af"``, ``"mpf"``), a dict with
        ``mean_overshoot``, ``mean_peak_ratio``, ``mean_recovery_delay_s``
        (over recovered responses), ``n_responses`` (link-contact pairs),
        ``n_recovered``, ``amplitude`` (mean over links of the median
        half peak-to-peak of z over contact-free one-period windows, see
        :func:`between_contacts_amplitude`) and ``period_s`` (median over
        links of the zero-crossing period).
    """
    if duration <= TRANSIENT + 1.0:
        raise ValueError(f"duration must exceed {TRANSIENT + 1.0} s, got {duration}")
    out_dir = Path(out_dir)
    params = snake.MatsuokaParams(c=c)
    t = time_grid(duration, dt)
    rng = np.random.default_rng(seed)
    left, right, onsets = contact_sequence(t, rng)
    p_e, p_f = snake.local_reflex(snake.contact_vector(left, right))
    n = t.size
    u = TONIC_INPUT
    free = snake.MatsuokaNetwork(snake.NUM_LINKS, params, "none").rollout(dt, n, u, u)
    ref = t >= TRANSIENT
    free_amp = [oscillation_amplitude(free[ref, i]) for i in range(snake.NUM_LINKS)]
    free_bias = [float(np.mean(free[ref, i])) for i in range(snake.NUM_LINKS)]
    free_period = oscillation_period(t[ref], free[ref, 0])
    if not np.isfinite(free_period):
        raise ValueError(f"the network does not oscillate with c={c}")
    any_contact = ((p_e + p_f) > 0).any(axis=1)
    window = max(1, round(free_period / dt))
    z = {}
    summary: dict = {"n_events": int(onsets.size), "free_period_s": free_period}
    summary["free_amplitude"] = free_amp
    for form in FORMS:
        z[form] = snake.MatsuokaNetwork(snake.NUM_LINKS, params, form).rollout(
            dt, n, u, u, p_e, p_f
        )
        overshoot, peak_ratio, delays = [], [], []
        for i in range(snake.NUM_LINKS):
            active = (p_e[:, i] + p_f[:, i]) > 0
            if pulse_intervals(active)[0].size == 0:
                continue
            hold_e, hold_f = plateau_values(p_e, active), plateau_values(p_f, active)
            settled = settled_levels(
                hold_e, hold_f, feedback=form, u_e=u, u_f=u, dt=dt, params=params
            )[:, i]
            m = measure_pulse_responses(
                t, z[form][:, i], active, settled, free_amp[i], free_period, free_bias[i]
            )
            overshoot.extend(m.overshoot)
            peak_ratio.extend(m.peak_ratio)
            delays.extend(m.recovery_delay)
        delays_arr = np.asarray(delays, dtype=float)
        recovered = np.isfinite(delays_arr)
        periods = [oscillation_period(t[ref], z[form][ref, i]) for i in range(snake.NUM_LINKS)]
        amplitudes = [
            between_contacts_amplitude(z[form][:, i], any_contact, window, ref)
            for i in range(snake.NUM_LINKS)
        ]
        summary[form] = {
            "mean_overshoot": float(np.mean(overshoot)) if overshoot else float("nan"),
            "mean_peak_ratio": float(np.mean(peak_ratio)) if peak_ratio else float("nan"),
            "mean_recovery_delay_s": (
                float(np.mean(delays_arr[recovered])) if recovered.any() else float("nan")
            ),
            "n_responses": len(overshoot),
            "n_recovered": int(np.count_nonzero(recovered)),
            "amplitude": float(np.nanmean(amplitudes)),
            "period_s": float(np.nanmedian(periods)),
        }
    png = write_network_figure(t, z, p_e - p_f, out_dir / "demo_cpg.png")
    summary["png"] = str(png)
    log.info("demo written to %s", png)
    return summary


def format_summary(summary: dict) -> str:
    """Readable table of :func:`run_demo`'s summary."""
    rows = [
        ("mean overshoot (peak/settled - 1)", "mean_overshoot", "{:.3f}"),
        ("mean peak / free amplitude", "mean_peak_ratio", "{:.2f}"),
        ("mean recovery delay [s]", "mean_recovery_delay_s", "{:.2f}"),
        ("responses (link x contact)", "n_responses", "{:d}"),
        ("recovered before next contact", "n_recovered", "{:d}"),
        ("amplitude between contacts (links)", "amplitude", "{:.3f}"),
        ("oscillation period [s]", "period_s", "{:.3f}"),
    ]
    lines = [
        f"contact events: {summary['n_events']}, free period {summary['free_period_s']:.3f} s, "
        "free amplitude per link " + ", ".join(f"{a:.3f}" for a in summary["free_amplitude"]),
        f"{'':40s}{'AF':>10s}{'MPF':>10s}",
    ]
    for label, key, fmt in rows:
        cells = "".join(f"{fmt.format(summary[form][key]):>10s}" for form in FORMS)
        lines.append(f"{label:40s}{cells}")
    lines.append(f"figure: {summary['png']}")
    return "\n".join(lines)


#: Maze of the default ``snake demo``: one the shipped AF-local controller gets through on
#: every host tried, also with 1e-6 relative noise on its observations (6 of 6 runs, with
#: the K_f 0.5 C1 and with the K_f 0.35 one). Outcomes of other seeds hinge on last-bit
#: differences between CPUs (docs/controllers.md).
MAZE_DEMO_SEED = 9


def run_from_args(args: argparse.Namespace) -> int:
    """Run the demo from parsed command-line arguments and print the summary."""
    if not args.cpg:
        return run_maze_from_args(args)
    seed = 0 if args.seed is None else args.seed
    summary = run_demo(args.out, duration=args.duration, dt=args.dt, c=args.c, seed=seed)
    print(format_summary(summary))
    return 0


def run_maze_from_args(args: argparse.Namespace) -> int:
    """The default ``snake demo``: one maze trial of a shipped controller."""
    from snake.control.maze_demo import run_maze_demo

    seed = MAZE_DEMO_SEED if args.seed is None else args.seed
    view = {k: getattr(args, k) for k in ("gui", "rerun", "mp4") if getattr(args, k)}
    if args.gui:
        view["speed"] = args.speed
    res = run_maze_demo(args.out, method=args.method, seed=seed, gif=not args.no_gif, **view)
    verdict = "reached the goal" if res["success"] else f"did not reach the goal ({res['outcome']})"
    print(f"{res['method']} in the maze (seed {res['seed']}): {verdict} at t = {res['time']:.1f} s;"
          f" contact feedback on L1 during {res['contact_steps']} steps")
    print(f"trajectory: {res['png']}")
    if res["gif"] is not None:
        print(f"animation:  {res['gif']}")
    if res.get("mp4") is not None:
        print(f"video:      {res['mp4']}")
    if args.rerun and args.rerun != "live":
        print(f"rerun:      {args.rerun}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``demo`` sub-command."""
    parser = subparsers.add_parser(
        "demo",
        help="AF-local controller in a maze (GIF + trajectory PNG); --cpg: AF vs MPF CPG demo",
        description="Default: one maze trial of the shipped AF-local controller (GIF and "
        "trajectory PNG coloured by the L1 reactive signal). --cpg: AF versus MPF feedback "
        "in the 4-link CPG network under a random contact sequence (writes a PNG).",
    )
    parser.add_argument("--cpg", action="store_true",
                        help="run the CPG-only AF vs MPF demo instead of the maze demo")
    parser.add_argument("--method", default="af-local",
                        choices=["c1", "af-local", "mpf-local", "af-learning", "mpf-learning",
                                 "c1+"], help="maze demo: controller")
    parser.add_argument("--no-gif", action="store_true", help="maze demo: skip the GIF")
    add_view_arguments(parser, "maze demo: ")
    parser.add_argument("--out", type=output_dir, default="out/demo", help="output directory")
    parser.add_argument("--duration", type=number(0.0, 1.0e5, lo_open=True), default=60.0,
                        help="--cpg: simulated time [s]")
    parser.add_argument("--dt", type=number(0.0, 1.0, lo_open=True), default=0.01,
                        help="--cpg: integration step [s]")
    parser.add_argument("--c", type=number(-1.0e3, 1.0e3), default=0.5,
                        help="--cpg: free-response tonic input c")
    parser.add_argument("--seed", type=nonnegative_int, default=None,
                        help=f"seed of the maze (default: {MAZE_DEMO_SEED}, a maze the shipped "
                        "AF-local completes; `snake eval` gives success rates over many "
                        "seeds) or of the --cpg contact sequence (default: 0)")
    parser.set_defaults(func=run_from_args)
