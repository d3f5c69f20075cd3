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

Per trial (``--csv``): outcome, time, path length, contact events (runs of steps with
N != 0, merged over gaps of at most :data:`EVENT_GAP` steps), contact and feedback steps,
whether the sensors touched in the last second before the trial ended. The summary
pairs every variant with ``c1`` of the same C1 file on the same goals: goals it rescues
(C1 failed, the variant succeeds) and goals it loses (the reverse).

Usage::

    python tools/reflex_outcomes.py --c1 new=python/snake/policies/c1.safetensors
        [--c1 old=OLD.safetensors] [--variants c1 af-local af-mirrored]
        [--seed 2000] [--goals 200] [--max-steps N] [--csv FILE]
"""

from __future__ import annotations

import argparse
import csv
import logging
import math
from collections.abc import Sequence

import numpy as np

from snake.argtypes import input_file, output_file, positive_int
from snake.control.controllers import load_controller
from snake.envs.contact_maze import ContactMazeEnv
from snake.experiments.runner import make_task_env
from snake.training.evaluate import run_trial

log = logging.getLogger("reflex_outcomes")

VARIANTS = ("c1", "af-local", "af-mirrored")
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


def make_variant(variant: str, c1_file: str):
    """``(controller, env)`` of ``variant`` driven by the C1 policy ``c1_file``."""
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    method = "c1" if variant == "c1" else "af-local"
    controller = load_controller(method, model_path=c1_file)
    env_cls = MirroredReflexMazeEnv if variant == "af-mirrored" else None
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


def summarize(rows: Sequence[dict]) -> list[dict]:
    """Per (C1 file, variant): success, jams, jams per contact event, and against ``c1``
    on the same goals the goals rescued and lost."""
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
               "rescued": "", "lost": "", "c1_failures": "", "c1_successes": ""}
        base = by_key.get((c1, "c1"))
        if variant != "c1" and base is not None:
            common = sorted(set(trials) & set(base))
            base_ok = {s: base[s]["outcome"] == "success" for s in common}
            row.update(rescued=sum(ok[s] and not base_ok[s] for s in common),
                       lost=sum(base_ok[s] and not ok[s] for s in common),
                       c1_failures=sum(not base_ok[s] for s in common),
                       c1_successes=sum(base_ok[s] for s in common))
        out.append(row)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--c1", action="append", required=True, metavar="LABEL=FILE",
                        help="a C1 policy file (repeat for several)")
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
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
    rows: list[dict] = []
    for label, path in specs:
        for variant in args.variants:
            controller, env = make_variant(variant, path)
            try:
                for seed in range(args.seed, args.seed + args.goals):
                    rows.append({"c1": label, "variant": variant,
                                 **trial_row(env, controller, seed, args.max_steps)})
            finally:
                env.close()
            log.info("%s %s: %d / %d goals", label, variant,
                     sum(r["outcome"] == "success" for r in rows[-args.goals:]), args.goals)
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
                 f"loses {s['lost']} of its {s['c1_successes']} successes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
