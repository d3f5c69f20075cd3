"""``snake experiment NAME``: the paper's experiments (:mod:`snake.experiments`) as commands.

One registration for every experiment: ``--quick``, ``--seed`` and ``--out``, the
experiment's own flags (its module's ``add_arguments(parser)``), then ``--config``,
``--set`` and ``--print-config`` (:mod:`snake.experiments.config`); the command reads the
effective settings and hands them to the module's ``main(args, settings)``. A report
(``summary``) registers its own parser (``add_parser(subparsers)``). As for the top-level
commands, only the module of the experiment that runs is imported.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Sequence
from pathlib import Path

import snake.experiments
from snake.argtypes import nonnegative_int
from snake.commands import add_commands
from snake.experiments import EXPERIMENTS, REPORTS
from snake.experiments.config import add_config_arguments, config_command

__all__ = ["HELP", "add_common_args", "add_parser", "written_line"]

#: ``snake experiment NAME`` -> its line in ``snake experiment --help``, in that order.
HELP = {
    "maze": "maze success of every method with Wilson intervals",
    "escape": "escaping task: finishing time per method and c",
    "waypoints": "square / triangle targets in a dense can array",
    "training": "training score curves of the five methods",
    "af-vs-mpf": "Remark 1: AF vs MPF response to contact pulses",
    "bias": "Proposition 1: output bias vs tonic / feedback bias",
    "contact-traces": "per-link N, p and z of one escape run per method",
    "headroom": "C1 alone, fixed feedback rules and their per-goal oracle on the validation "
                "goals",
    "stability": "blow-up scan: every task, method and physics",
    "feedback-scale": "the local reflex at each feedback gain on the validation goals: the "
                      "closed-loop scale choice",
    "summary": "docs/results.md: the paper's claims from the result files",
}


def add_common_args(parser: argparse.ArgumentParser, name: str) -> None:
    """``--quick``, ``--seed`` and ``--out`` (default ``out/experiments/<name>``)."""
    parser.add_argument("--quick", action="store_true",
                        help="small run (a few seconds) that checks the whole pipeline")
    parser.add_argument("--seed", type=nonnegative_int, help="base seed")
    parser.add_argument("--out", type=Path, default=Path("out/experiments") / name,
                        help=f"output directory (default: out/experiments/{name})")


def _add_experiment(sub: argparse._SubParsersAction, name: str,
                    rest: Sequence[str] | None) -> None:
    if name in REPORTS:
        importlib.import_module(f"snake.experiments.{REPORTS[name]}").add_parser(sub)
        return
    module = importlib.import_module(f"snake.experiments.{EXPERIMENTS[name]}")
    p = sub.add_parser(name, help=HELP[name], description=module.__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_args(p, name)
    module.add_arguments(p)
    add_config_arguments(p, name)
    p.set_defaults(func=config_command(p, name, _reporting_written(module.main)))


def _files(out: Path) -> dict[Path, int]:
    """Files under ``out`` with their modification times [ns]."""
    return {f: f.stat().st_mtime_ns for f in out.rglob("*") if f.is_file()} \
        if out.is_dir() else {}


def written_line(out: Path, files: Sequence[Path]) -> str:
    """``wrote OUT/{a.csv, b.png}``: the one line of a command's written files."""
    names = ", ".join(str(Path(f).relative_to(out)) for f in sorted(files))
    return f"wrote {out}/{{{names}}}"


def _reporting_written(main):
    """``main(args, settings)`` that also prints the files it wrote (new or changed under
    ``--out``) as one :func:`written_line` on stdout."""
    def run(args: argparse.Namespace, settings: dict) -> int:
        out = Path(args.out)
        before = _files(out)
        code = main(args, settings)
        written = [f for f, mtime in _files(out).items() if before.get(f) != mtime]
        if written:
            print(written_line(out, written))
        return code

    return run


def _without_tables(doc: str) -> str:
    """``doc`` without its reStructuredText tables (the NAME list of ``--help`` says the same,
    aligned)."""
    paragraphs = [par for par in doc.strip().split("\n\n") if not par.lstrip().startswith("==")]
    return "\n\n".join(paragraphs)


def add_parser(subparsers: argparse._SubParsersAction,
               words: Sequence[str] | None = None) -> None:
    """Register ``snake experiment``; ``words``: the command words after ``experiment``
    (only that experiment's module is imported; None: every experiment's)."""
    parser = subparsers.add_parser(
        "experiment", help="reproduce the paper's experiments (figures, tables)",
        description=_without_tables(snake.experiments.__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="experiment", metavar="NAME")
    names = (*EXPERIMENTS, *REPORTS)  # a name missing from HELP fails here, in every test
    add_commands(sub, {name: HELP[name] for name in names}, _add_experiment, words)
    parser.set_defaults(func=lambda _args: parser.print_help() or 2)
