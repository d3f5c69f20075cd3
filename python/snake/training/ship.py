"""Ship a trained checkpoint into the package (:mod:`snake.policies`) with its provenance.

``python -m snake.training.ship c1 --run-dir runs/c1 --checkpoint ckpt_X.zip
--command "snake train c1 ..." [--eval results.json]`` writes (``--checkpoint best``: the
run's validation-best checkpoint, :func:`snake.training.validation.best_checkpoint`, of a
run trained with ``--eval-every``)

* ``snake/policies/<stem>.safetensors`` -- the checkpoint's policy weights
  (:mod:`snake.learning.policy_file`: loaded without unpickling),
* ``snake/policies/<stem>.json`` -- the ``network`` the weights belong to, command, seed,
  the controller ``settings`` the policy
  runs with (:mod:`snake.control.settings`), the run's ``recipe.json`` (env and PPOC
  settings), checkpoint name and step count, training wall time, evaluation results,
  ``validation`` (the validation seeds, how the checkpoint was chosen and its validation
  score, when the run has ``evaluations.csv``),
* ``snake/policies/<stem>_curve.png`` -- the training curve of the run up to that
  checkpoint (episode return; C1 also the curriculum level and goal success rate; for a
  behaviour clone shipped before any PPOC step, its loss per cloning epoch).

:func:`convert_policy` turns an SB3 zip that is already shipped or exported (with its JSON)
into the same form; ``tools/convert_policies.py`` runs it on the package's zips.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import logging
import os
from importlib import resources
from pathlib import Path

from snake.control.registry import POLICY_NAMES
from snake.control.settings import policy_settings
from snake.learning.policy_file import POLICY_SUFFIX, load_policy, save_policy
from snake.training.validation import best_checkpoint, read_evaluations

log = logging.getLogger(__name__)

__all__ = ["convert_policy", "read_progress", "read_warm_start", "ship_policy",
           "write_training_curve"]


def read_progress(run_dir: str | Path) -> list[dict[str, float]]:
    """All ``logs/run_*/progress.csv`` rows of a run, in step order (numeric columns only)."""
    rows: list[dict[str, float]] = []
    runs = sorted(Path(run_dir).glob("logs/run_*/progress.csv"),
                  key=lambda p: int(p.parent.name.split("_")[1]))
    for path in runs:
        with path.open() as f:
            for row in csv.DictReader(f):
                rows.append({k: float(v) for k, v in row.items() if v not in ("", None)})
    rows.sort(key=lambda r: r.get("time/total_timesteps", 0.0))
    return rows


def write_training_curve(run_dir: str | Path, png: str | Path, title: str,
                         until_steps: int | None = None) -> Path:
    """Plot episode return (C1's curriculum columns, validation success) against env steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in read_progress(run_dir)
            if until_steps is None or r.get("time/total_timesteps", 0) <= until_steps]
    steps = [r["time/total_timesteps"] for r in rows if "rollout/ep_rew_mean" in r]
    ret = [r["rollout/ep_rew_mean"] for r in rows if "rollout/ep_rew_mean" in r]
    has_cur = any("curriculum/success_rate" in r for r in rows)
    evals = [r for r in read_evaluations(run_dir)
             if until_steps is None or r["timesteps"] <= until_steps]
    warm = read_warm_start(run_dir)
    if warm is not None and not steps:  # the behaviour clone itself: its loss curve
        return _write_clone_curve(warm, png, title)
    n_axes = 1 + has_cur + bool(evals)
    fig, axes = plt.subplots(n_axes, 1, figsize=(6.5, 1.0 + 2.3 * n_axes),
                             dpi=100, sharex=True, squeeze=False)
    ax = axes[0, 0]
    ax.plot(steps, ret, color="tab:blue")
    ax.set_ylabel("episode return")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if has_cur:
        ax2 = axes[1, 0]
        cs = [(r["time/total_timesteps"], r["curriculum/success_rate"], r["curriculum/level"])
              for r in rows if "curriculum/success_rate" in r]
        ax2.plot([c[0] for c in cs], [c[1] for c in cs], color="tab:green",
                 label="goal success (last 200 goals)")
        ax2.set_ylabel("success rate")
        ax2.set_ylim(0, 1)
        ax3 = ax2.twinx()
        ax3.step([c[0] for c in cs], [c[2] for c in cs], color="tab:red", where="post",
                 label="curriculum level")
        ax3.set_ylabel("level", color="tab:red")
        ax2.legend(loc="upper left", fontsize=8)
        ax2.grid(alpha=0.3)
    if evals:
        ax4 = axes[-1, 0]
        x = [r["timesteps"] for r in evals]
        ax4.plot(x, [r["success_rate"] for r in evals], "o-", color="tab:green",
                 label=f"validation success ({int(evals[-1]['goals'])} goals)")
        ax4.fill_between(x, [r["wilson_low"] for r in evals], [r["wilson_high"] for r in evals],
                         color="tab:green", alpha=0.2, lw=0, label="Wilson 95 %")
        ax4.set_ylabel("success rate")
        ax4.set_ylim(0, 1)
        ax4.legend(loc="lower right", fontsize=8)
        ax4.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("env steps (all robots)")
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)
    return Path(png)


def read_warm_start(run_dir: str | Path) -> dict | None:
    """The run's ``warm_start.json`` (:class:`snake.training.warm_start.CloneWarmStart`)."""
    path = Path(run_dir) / "warm_start.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _write_clone_curve(warm: dict, png: str | Path, title: str) -> Path:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 3.2), dpi=100)
    epochs = range(1, len(warm["losses"]) + 1)
    for key, label in (("mean_mse", "action MSE"), ("option_ce", "option cross-entropy"),
                       ("beta_bce", "termination BCE")):
        values = [e[key] for e in warm["losses"]]
        if max(values) > 0:  # one option (R2): the cross-entropy is 0, nothing to plot
            ax.semilogy(epochs, values, label=label)
    ax.set_xlabel(f"behaviour-cloning epoch ({warm['samples']} teacher steps)")
    ax.set_ylabel("loss")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)
    return Path(png)


def ship_policy(name: str, run_dir: str | Path, checkpoint: str, command: str,
                eval_results: list | None = None, notes: str = "",
                dest: str | Path | None = None) -> Path:
    """Copy ``run_dir/checkpoints/checkpoint`` into the package with its metadata and curve.

    Parameters
    ----------
    name : str
        Key of :data:`snake.control.registry.POLICY_NAMES`.
    run_dir : str or Path
    checkpoint : str
        File name in ``run_dir/checkpoints``, or ``"best"``: the validation-best one.
    command : str
        The exact training command of the run.
    eval_results : list, optional
        ``snake eval --json`` output measured on this checkpoint.
    notes : str
    dest : str or Path, optional
        Target folder (default: the installed :mod:`snake.policies` folder).

    Returns
    -------
    Path
        The shipped weights (``<stem>.safetensors``).
    """
    run_dir = Path(run_dir)
    chosen = "given"
    if checkpoint == "best":
        checkpoint, chosen = best_checkpoint(run_dir)["checkpoint"], "validation-best"
    src = run_dir / "checkpoints" / checkpoint
    if not src.is_file():
        raise FileNotFoundError(src)
    steps = int(src.stem.split("_")[1])
    stem = POLICY_NAMES[name]
    dest = Path(dest) if dest else Path(str(resources.files("snake.policies")))
    rows = [r for r in read_progress(run_dir) if r.get("time/total_timesteps", 0) <= steps]
    wall = 0.0
    last_elapsed = None
    for r in rows:  # time_elapsed restarts at every resume
        t = r.get("time/time_elapsed", 0.0)
        if last_elapsed is not None and t >= last_elapsed:
            wall += t - last_elapsed
        last_elapsed = t
    recipe = json.loads((run_dir / "recipe.json").read_text())
    warm = read_warm_start(run_dir)
    if warm is not None:  # collecting the teacher data and cloning precede the PPOC steps
        wall += warm["wall_time_s"]
    meta = {
        "name": name,
        "command": command,
        "seed": recipe.get("seed"),
        # what the policy runs with (snake.control.settings), from the run's record
        "settings": policy_settings(src).to_dict(),
        "recipe": recipe,
        "checkpoint": checkpoint,
        "num_timesteps": steps,
        "training_wall_time_s": round(wall, 1),
        "final_rollout": rows[-1] if rows else {},
        "warm_start": ({k: v for k, v in warm.items() if k != "losses"}
                       | {"final_losses": warm["losses"][-1]}) if warm else None,
        "evaluation": eval_results or [],
        "validation": _validation_record(run_dir, checkpoint, chosen),
        "notes": notes,
        "files": {"policy": f"{stem}{POLICY_SUFFIX}", "curve": f"{stem}_curve.png"},
    }
    # the run's own checkpoint (the shipper trained it): unpickled once, shipped as tensors
    weights = save_policy(load_policy(src, trust=True), dest / stem,
                          json.loads(json.dumps(meta, default=str)))
    _drop_stale_zip(dest / f"{stem}.zip")
    write_training_curve(run_dir, dest / f"{stem}_curve.png",
                         f"{name}: {command.split(' --run-dir')[0]}", until_steps=steps)
    log.info("shipped %s (%d steps) to %s", name, steps, weights)
    return weights


def _validation_record(run_dir: Path, checkpoint: str, chosen: str) -> dict | None:
    """How the checkpoint was chosen and its score on the validation goals (None: no record)."""
    rows = read_evaluations(run_dir)
    if not rows:
        return None
    mine = [r for r in rows if r["checkpoint"] == checkpoint]
    best = best_checkpoint(run_dir) if (run_dir / "best_checkpoint.json").is_file() else None
    return {"chosen": chosen, "checkpoint": checkpoint,
            "score": mine[-1] if mine else None,
            "validation_seeds": best["validation_seeds"] if best else None,
            "task": best["task"] if best else None,
            "best": {k: best[k] for k in ("checkpoint", "success_rate", "wilson_low",
                                          "wilson_high")} if best else None,
            "evaluations": len(rows)}


def _drop_stale_zip(path: Path) -> None:
    if path.is_file():
        path.unlink()
        log.info("removed %s (replaced by %s%s)", path, path.stem, POLICY_SUFFIX)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def convert_policy(src: str | os.PathLike, dest_stem: str | os.PathLike | None = None,
                   trust: bool = False, remove_zip: bool = False) -> Path:
    """Turn an SB3 PPOC zip into ``<stem>.safetensors`` + ``<stem>.json``.

    The metadata is the zip's own ``<zip stem>.json`` (a shipped or exported policy) if
    present, else a new record of a run checkpoint: its ``settings`` and ``recipe``
    (:func:`snake.control.settings.policy_settings`, ``<run>/recipe.json``). Either way
    ``network``, ``files.policy`` and ``converted_from`` (file name and SHA-256 of the zip)
    are set.

    Parameters
    ----------
    src : str or os.PathLike
        The zip. It is unpickled: a run checkpoint, or ``trust=True``
        (:func:`snake.learning.policy_file.load_policy`).
    dest_stem : str or os.PathLike, optional
        Output path without suffix (default: next to ``src``, same stem).
    trust : bool
    remove_zip : bool
        Delete ``src`` after writing (the package ships no zips).

    Returns
    -------
    Path
        The weights file.
    """
    src = Path(src)
    policy = load_policy(src, trust=trust)
    stem = Path(dest_stem) if dest_stem is not None else src.with_suffix("")
    own = src.with_suffix(".json")
    if own.is_file():
        meta = json.loads(own.read_text())
        if not isinstance(meta, dict):
            raise ValueError(f"{own}: expected a JSON object")
    else:
        recipe = src.parent.parent / "recipe.json"
        meta = {"settings": policy_settings(src).to_dict(),
                "recipe": json.loads(recipe.read_text()) if recipe.is_file() else None,
                "checkpoint": src.name}
    meta["files"] = {**(meta.get("files") or {}), "policy": f"{stem.name}{POLICY_SUFFIX}"}
    meta["converted_from"] = {"file": src.name, "sha256": _sha256(src)}
    weights = save_policy(policy, stem, meta)
    if remove_zip:
        _drop_stale_zip(src)
    log.info("converted %s -> %s", src, weights)
    return weights


def main(argv: list[str] | None = None) -> int:
    """Command line of the module (see the module docstring)."""
    p = argparse.ArgumentParser(prog="python -m snake.training.ship", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", choices=sorted(POLICY_NAMES))
    p.add_argument("--run-dir", required=True)
    p.add_argument("--checkpoint", required=True,
                   help="file name in <run-dir>/checkpoints, or 'best' (validation-best)")
    p.add_argument("--command", required=True)
    p.add_argument("--eval", default=None, help="snake eval --json output")
    p.add_argument("--notes", default="")
    p.add_argument("--dest", default=None,
                   help="target folder, e.g. python/snake/policies of a checkout "
                   "(default: the installed snake.policies)")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO)
    results = json.loads(Path(args.eval).read_text()) if args.eval else None
    ship_policy(args.name, args.run_dir, args.checkpoint, args.command, results, args.notes,
                dest=args.dest)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
