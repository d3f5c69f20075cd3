"""What the local reflex changes in the maze: paired outcomes of C1 and AF-local per goal.

For each C1 policy file given (``LABEL=FILE``, e.g. the shipped C1 and an older one from
git history) and each variant, the maze trials of seeds ``seed .. seed + goals - 1`` (the
trials of ``snake experiment maze``, :func:`snake.training.evaluate.run_trial`) are run
with a per-step hook that records the contact vector N and the feedback p. Variants:

* ``c1``: no feedback (the goal tracker alone);
* ``af-local``: the shipped AF reflex (:func:`snake.local_reflex`);
* ``af-mirrored``: the same reflex with p_e and p_f swapped, so each contact bends the
  link towards the touched side instead of away from it. A control: if it changes the
  outcomes as often and as much as the reflex, the reflex acts as a perturbation and its
  direction does not matter.
* ``af-persistent``: the reflex on link i only once the sensors of its reflex set D_i have
  touched for ``--hold-steps`` control steps in a row (one variant per value,
  ``af-persistent-<steps>``): does a contact that lasts mark a jam?
* ``af-stalled``: the reflex on link i only once its sensors touch while the robot's
  centre of mass has moved less than DIST [m] in the last WINDOW steps (``--stall
  WINDOW:DIST``, one variant each, ``af-stalled-<window>-<dist>``), and from then until
  that link's contact ends: does a stop mark a jam?
* ``mpf-local``: the shipped MPF reflex (the same map into the membrane potential).
* ``c1-nudged``: C1 with p_e = ``--nudge`` on every link for the one step after the
  first sensor contact, nothing else (1 % of the reflex's full scale, once). A control:
  what a perturbation with no meaning does to the trajectories and the outcomes.

The gates are diagnostics, written here on top of :func:`snake.local_reflex` and
:func:`snake.link_contact_triggered`; none is a shipped controller.

Per trial (``--csv``): outcome, time, path length, contact events (runs of steps with
N != 0, merged over gaps of at most :data:`EVENT_GAP` steps), contact and feedback steps,
whether the sensors touched in the last second before the trial ended. The summary
pairs every variant with ``c1`` of the same C1 file on the same goals: goals it rescues
(C1 failed, the variant succeeds) and goals it loses (the reverse).

Usage::

    python tools/reflex_outcomes.py --c1 new=python/snake/policies/c1.safetensors
        [--c1 old=OLD.safetensors] [--variants c1 af-local af-mirrored ...]
        [--hold-steps 9 ...] [--stall 9:0.01 ...] [--nudge 0.01]
        [--seed 2000] [--goals 200] [--max-steps N] [--csv FILE]
"""

from __future__ import annotations

import argparse
import collections
import csv
import functools
import logging
import math
from collections.abc import Sequence

import numpy as np

import snake
from snake.argtypes import input_file, output_file, positive_float, positive_int
from snake.control.controllers import load_controller
from snake.envs.contact_maze import ContactMazeEnv
from snake.experiments.runner import make_task_env
from snake.training.evaluate import run_trial

log = logging.getLogger("reflex_outcomes")

#: Steps (0.2 s at 30 Hz) without contact that still belong to one contact event.
EVENT_GAP = 6
#: A trial "ends in contact" if N was nonzero within this many final steps (1 s).
END_WINDOW = 30
COLUMNS = ("c1", "variant", "seed", "outcome", "time_s", "path_m", "first_contact_s",
           "contact_events", "contact_steps", "feedback_steps", "contact_at_end")


class MirroredReflexMazeEnv(ContactMazeEnv):
    """The maze with the local reflex's p_e and p_f swapped (bend towards the contact)."""

    def _preprocess_action(self, action):
        tonic, option, p_e, p_f = super()._preprocess_action(action)
        self.feedback_p = (p_f, p_e)
        return tonic, option, p_f, p_e


class _GatedReflexMazeEnv(ContactMazeEnv):
    """The maze with the local reflex kept only on the links :meth:`gate` opens."""

    def gate(self, touched: np.ndarray) -> np.ndarray:
        """Links (4,) bool to feed this step, from the links whose sensors touch (4,) bool."""
        raise NotImplementedError

    def _preprocess_action(self, action):
        tonic, option, p_e, p_f = super()._preprocess_action(action)
        # a link touches: a nonzero reading among the sensors of its reflex set D_i
        touched = np.asarray(snake.link_contact_triggered(self.sigma_left, self.sigma_right,
                                                          0.0), bool)
        on = self.gate(touched)
        p_e, p_f = np.where(on, p_e, 0.0), np.where(on, p_f, 0.0)
        self.feedback_p = (p_e, p_f)
        return tonic, option, p_e, p_f


class PersistentReflexMazeEnv(_GatedReflexMazeEnv):
    """The maze with the local reflex on link i only after D_i touched ``hold_steps`` in a row.

    Parameters
    ----------
    hold_steps : int
        Consecutive control steps (>= 1) with a nonzero reading among the sensors of link
        i's reflex set (:func:`snake.link_contact_triggered` at eps 0) before link i is fed.
    """

    def __init__(self, *args, hold_steps: int = 9, **kwargs) -> None:
        if hold_steps < 1:
            raise ValueError(f"hold_steps must be >= 1, got {hold_steps}")
        self.hold_steps = int(hold_steps)
        self.touch_steps = np.zeros(4, int)
        super().__init__(*args, **kwargs)

    def reset(self, *args, **kwargs):
        self.touch_steps = np.zeros(4, int)
        return super().reset(*args, **kwargs)

    def gate(self, touched: np.ndarray) -> np.ndarray:
        self.touch_steps = np.where(touched, self.touch_steps + 1, 0)
        return self.touch_steps >= self.hold_steps


class StalledReflexMazeEnv(_GatedReflexMazeEnv):
    """The maze with the local reflex on link i from a contact during a stall to its end.

    Parameters
    ----------
    window : int
        Control steps (>= 1) over which the stall is measured.
    distance : float
        Stalled = the centre of mass moved less than this over the last ``window`` steps [m].
    """

    def __init__(self, *args, window: int = 9, distance: float = 0.01, **kwargs) -> None:
        if window < 1 or not distance > 0:
            raise ValueError(f"need window >= 1 and distance > 0, got {window}, {distance}")
        self.window, self.distance = int(window), float(distance)
        self.engaged = np.zeros(4, bool)
        self.com_history: collections.deque = collections.deque(maxlen=self.window + 1)
        super().__init__(*args, **kwargs)

    def reset(self, *args, **kwargs):
        out = super().reset(*args, **kwargs)
        self.engaged = np.zeros(4, bool)
        self.com_history.clear()
        self.com_history.append(self.com_pos.copy())
        return out

    def step(self, action):
        out = super().step(action)
        self.com_history.append(self.com_pos.copy())
        return out

    def stalled(self) -> bool:
        """Whether the centre of mass moved less than ``distance`` in the last ``window`` steps."""
        h = self.com_history
        return len(h) == h.maxlen and float(np.hypot(*(h[-1] - h[0]))) < self.distance

    def gate(self, touched: np.ndarray) -> np.ndarray:
        self.engaged = touched & (self.engaged | self.stalled())
        return self.engaged


class NudgedMazeEnv(ContactMazeEnv):
    """C1's maze (no feedback) with p_e = ``nudge`` on every link for one step, the step
    after the first sensor contact of the trial."""

    def __init__(self, *args, nudge: float = 0.01, **kwargs) -> None:
        if not nudge > 0:
            raise ValueError(f"nudge must be > 0, got {nudge}")
        self.nudge = float(nudge)
        self.nudged = False
        super().__init__(*args, **kwargs)

    def reset(self, *args, **kwargs):
        self.nudged = False
        return super().reset(*args, **kwargs)

    def _preprocess_action(self, action):
        tonic, option, p_e, p_f = super()._preprocess_action(action)
        if not self.nudged and np.any(self.contact != 0):
            self.nudged = True
            p_e = np.full(4, self.nudge)
            self.feedback_p = (p_e, p_f)
        return tonic, option, p_e, p_f


def stall_spec(text: str) -> tuple[int, float]:
    """``WINDOW:DIST`` -> ``(window steps >= 1, distance > 0 m)`` (argparse type)."""
    window, sep, dist = text.partition(":")
    try:
        spec = (int(window), float(dist))
    except ValueError:
        spec = None
    if not sep or spec is None or spec[0] < 1 or not (math.isfinite(spec[1]) and spec[1] > 0):
        raise argparse.ArgumentTypeError(f"expected WINDOW:DIST with WINDOW >= 1 steps and "
                                         f"DIST > 0 m, got {text!r}")
    return spec


def variant_label(variant: str, param=None) -> str:
    """The CSV name of a variant: the gated ones carry their parameters."""
    if variant == "af-persistent":
        return f"af-persistent-{param}"
    if variant == "af-stalled":
        return f"af-stalled-{param[0]}-{param[1]:g}"
    return variant


def contact_events(touch: np.ndarray, gap: int = EVENT_GAP) -> list[tuple[int, int]]:
    """``(first, last)`` step of each contact event of a per-step touch flag (n,).

    Touching steps separated by at most ``gap`` untouched steps are one event.
    """
    steps = np.flatnonzero(np.asarray(touch, bool))
    if steps.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(steps) > gap + 1)
    firsts = np.concatenate([[steps[0]], steps[breaks + 1]])
    lasts = np.concatenate([steps[breaks], [steps[-1]]])
    return [(int(a), int(b)) for a, b in zip(firsts, lasts, strict=True)]


#: Per variant: the controller's method, the env class, and the names of the env's
#: keyword arguments its parameter sets (a tuple parameter gives one value per name).
VARIANT_SETUP = {
    "c1": ("c1", None, ()),
    "af-local": ("af-local", None, ()),
    "af-mirrored": ("af-local", MirroredReflexMazeEnv, ()),
    "af-persistent": ("af-local", PersistentReflexMazeEnv, ("hold_steps",)),
    "af-stalled": ("af-local", StalledReflexMazeEnv, ("window", "distance")),
    "c1-nudged": ("c1", NudgedMazeEnv, ("nudge",)),
    "mpf-local": ("mpf-local", None, ()),
}
VARIANTS = tuple(VARIANT_SETUP)


def make_variant(variant: str, c1_file: str, param=None):
    """``(controller, env)`` of ``variant`` driven by the C1 policy ``c1_file``.

    ``param``: the hold steps of ``af-persistent``, ``(window, distance)`` of
    ``af-stalled``, the nudge of ``c1-nudged`` (default: the class's).
    """
    if variant not in VARIANT_SETUP:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    method, env_cls, names = VARIANT_SETUP[variant]
    controller = load_controller(method, model_path=c1_file)
    if param is not None and names:
        values = param if isinstance(param, tuple) else (param,)
        env_cls = functools.partial(env_cls, **dict(zip(names, values, strict=True)))
    return controller, make_task_env(controller, "maze", env_cls=env_cls)


def trial_row(env, controller, seed: int, max_steps: int | None = None) -> dict:
    """One maze trial and its contact statistics (the columns of :data:`COLUMNS`)."""
    t, touch, fed, head = [], [], [], []

    def on_step(info: dict, _reward: float) -> None:
        t.append(float(info["time"]))
        touch.append(bool(np.any(np.asarray(info["contact"]) != 0)))
        fed.append(bool(np.any(info["feedback_p_e"]) or np.any(info["feedback_p_f"])))
        head.append(np.asarray(env.unwrapped.head, float).copy())

    trial = run_trial(env, controller, seed, max_steps, on_step=on_step)
    events = contact_events(np.array(touch))
    head = np.array(head)
    path = float(np.sum(np.linalg.norm(np.diff(head, axis=0), axis=1))) if len(head) > 1 else 0.0
    return {"seed": seed, "outcome": trial.outcome, "time_s": round(trial.time, 3),
            "path_m": round(path, 3),
            "first_contact_s": round(t[events[0][0]], 3) if events else math.nan,
            "contact_events": len(events), "contact_steps": int(sum(touch)),
            "feedback_steps": int(sum(fed)),
            "contact_at_end": bool(events) and len(t) - 1 - events[-1][1] < END_WINDOW}


def _path_key(row: dict) -> tuple:
    """What tells two trials of one goal apart: outcome, end time and path length."""
    return row["outcome"], float(row["time_s"]), float(row["path_m"])


def summarize(rows: Sequence[dict]) -> list[dict]:
    """Per (C1 file, variant): success, jams, jams per contact event, and against ``c1``
    on the same goals the goals rescued and lost and the trials that diverged (another
    outcome, end time or path length: the feedback changed the run)."""
    by_key: dict[tuple[str, str], dict[int, dict]] = {}
    for r in rows:
        by_key.setdefault((r["c1"], r["variant"]), {})[int(r["seed"])] = r
    out = []
    for (c1, variant), trials in by_key.items():
        ok = {s: r["outcome"] == "success" for s, r in trials.items()}
        jams = sum(r["outcome"] == "jammed" for r in trials.values())
        events = sum(int(r["contact_events"]) for r in trials.values())
        row = {"c1": c1, "variant": variant, "goals": len(trials),
               "successes": sum(ok.values()), "jammed": jams,
               "contact_events": events,
               "jams_per_event": round(jams / events, 4) if events else math.nan,
               "rescued": "", "lost": "", "c1_failures": "", "c1_successes": "",
               "diverged": ""}
        base = by_key.get((c1, "c1"))
        if variant != "c1" and base is not None:
            common = sorted(set(trials) & set(base))
            base_ok = {s: base[s]["outcome"] == "success" for s in common}
            row.update(rescued=sum(ok[s] and not base_ok[s] for s in common),
                       lost=sum(base_ok[s] and not ok[s] for s in common),
                       c1_failures=sum(not base_ok[s] for s in common),
                       c1_successes=sum(base_ok[s] for s in common))
            row["diverged"] = sum(_path_key(trials[s]) != _path_key(base[s]) for s in common)
        out.append(row)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--c1", action="append", required=True, metavar="LABEL=FILE",
                        help="a C1 policy file (repeat for several)")
    parser.add_argument("--variants", nargs="+", choices=VARIANTS,
                        default=["c1", "af-local", "af-mirrored"])
    parser.add_argument("--hold-steps", nargs="+", type=positive_int, default=[9],
                        help="af-persistent: contact steps in a row before a link is fed "
                             "(one variant per value)")
    parser.add_argument("--stall", nargs="+", type=stall_spec, default=[(9, 0.01)],
                        metavar="WINDOW:DIST",
                        help="af-stalled: the stall test, COM moved < DIST m in WINDOW steps "
                             "(one variant per value)")
    parser.add_argument("--nudge", type=positive_float, default=0.01,
                        help="c1-nudged: p_e on every link for one step after the first "
                             "contact")
    parser.add_argument("--seed", type=int, default=2000)
    parser.add_argument("--goals", type=positive_int, default=200)
    parser.add_argument("--max-steps", type=positive_int, default=None)
    parser.add_argument("--csv", type=output_file, default=None, help="per-trial rows")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    specs = []
    for item in args.c1:
        label, sep, path = item.partition("=")
        if not sep or not label or not path:
            parser.error(f"--c1 takes LABEL=FILE, got {item!r}")
        try:  # a missing or malformed policy: one line before any trial runs
            load_controller("c1", model_path=input_file(path))
        except (argparse.ArgumentTypeError, OSError, ValueError) as err:
            parser.error(f"--c1 {item}: {err}")
        specs.append((label, path))
    params = {"af-persistent": args.hold_steps, "af-stalled": args.stall,
              "c1-nudged": [args.nudge]}
    rows: list[dict] = []
    for label, path in specs:
        for variant in args.variants:
            for param in params.get(variant, [None]):
                name = variant_label(variant, param)
                controller, env = make_variant(variant, path, param)
                try:
                    for seed in range(args.seed, args.seed + args.goals):
                        rows.append({"c1": label, "variant": name,
                                     **trial_row(env, controller, seed, args.max_steps)})
                finally:
                    env.close()
                log.info("%s %s: %d / %d goals", label, name,
                         sum(r["outcome"] == "success" for r in rows[-args.goals:]),
                         args.goals)
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            writer = csv.DictWriter(fh, COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
    for s in summarize(rows):
        log.info("%-6s %-12s %3d / %3d goals, %3d jammed, %.3f jams per contact event%s",
                 s["c1"], s["variant"], s["successes"], s["goals"], s["jammed"],
                 s["jams_per_event"],
                 "" if s["rescued"] == "" else
                 f", rescues {s['rescued']} of C1's {s['c1_failures']} failures, "
                 f"loses {s['lost']} of its {s['c1_successes']} successes, "
                 f"{s['diverged']} trials diverged from C1's")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
