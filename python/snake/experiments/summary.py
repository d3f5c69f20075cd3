"""``snake experiment summary``: the paper's claims against the result files, on one page.

As rl-baselines3-zoo's ``benchmark.md``, ``docs/results.md`` is generated, never edited: a
declarative spec (``docs/results/claims.yml``) names per claim the paper's statement, the
result folder under ``docs/results/``, the rows of its CSV / JSON files to count, the
command that writes them and the page that explains them; this module reads those files and
writes one table, claim | paper | here | verdict | command | page. Rates are counted from
the rows (``successes`` of ``trials``, or rows matching an outcome) with their Wilson 95 %
interval; per-seed rates as mean ± std over the seeds; single values as written.

A result folder listed under ``invalidated`` in the spec (results of a model or policy that
changed, being regenerated) shows no numbers, only that state; a folder whose file is not
there (yet) says so. The same command rewrites the README's short table (paper claim ->
verdict, between two marker lines). Regenerating after new results is ``snake experiment
summary``; ``--check`` fails when the page or the README's table differ from what the files
give.

Spec format (YAML)::

    invalidated: [maze]            # result folders shown as being regenerated
    claims:
      - claim: "Maze: contact feedback beats goal tracking alone"
        paper: "AF-learning highest success"
        result: maze               # docs/results/maze/
        command: snake experiment maze --out docs/results/maze
        page: results/maze/README.md
        verdict: not reproduced
        here:                      # one cell; each measure a "label value" part
          - label: C1
            file: maze_summary.csv
            where: {method: c1}    # the rows counted (column: value)
            successes: successes   # Wilson of sum(successes) / sum(trials) over them
            trials: goals
          - label: AF-local
            file: maze_trials.csv
            where: {method: af-local}
            count: {outcome: success}   # Wilson of the matching rows among them
          - label: AF-learning
            file: maze_trials.csv
            where: {method: af-learning}
            count: {outcome: success}
            per: policy            # one rate per policy (seed): mean ± std over them
          - label: overshoot
            file: remark1_summary.csv
            where: {side: e, form: mpf}
            value: mean_overshoot  # the one matching row's value
            format: "{:.2f}"
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import math
import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from snake.analysis.stats import wilson_interval

__all__ = ["Measure", "SpecError", "generate", "load_spec", "measure_cell", "read_rows", "render",
           "render_readme_table", "replace_readme_table"]

log = logging.getLogger(__name__)

#: Shown in the "here" cell of a claim whose result folder is being regenerated.
INVALIDATED = "invalidated — being regenerated"
#: Keys of a claim and of one measure in the spec.
CLAIM_KEYS = {"claim", "paper", "result", "command", "page", "verdict", "here"}
MEASURE_KEYS = {"label", "file", "where", "count", "successes", "trials", "per", "value",
                "std", "format", "unit", "records"}
COLUMNS = ("claim", "paper", "here", "verdict", "command", "page")


class SpecError(ValueError):
    """The claims spec is malformed, or a measure names rows or columns a file lacks."""


Measure = Mapping[str, Any]


def read_rows(path: Path, records: str | None = None) -> list[dict[str, Any]]:
    """The records of a result file: CSV (header row), JSON Lines or JSON.

    A JSON file is a list of objects, or an object: then its list ``records`` (e.g.
    ``speed_vs_kf`` of ``envelope.json``), or, without ``records``, the object as one record.
    A list of one object with ``records`` (``snake eval --json``: ``[{..., "trials": [...]}]``)
    gives that object's list.
    """
    if path.suffix == ".csv":
        with path.open(newline="") as f:
            return list(csv.DictReader(f))
    if path.suffix == ".jsonl":
        return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    if path.suffix == ".json":
        data = json.loads(path.read_text())
        if isinstance(data, list) and len(data) == 1 and records is not None:
            data = data[0]
        if isinstance(data, dict):
            data = [data] if records is None else data.get(records)
        if isinstance(data, list) and all(isinstance(r, dict) for r in data):
            return data
        where = f" under {records!r}" if records else ""
        raise SpecError(f"{path}: needs a list of objects{where}")
    raise SpecError(f"{path}: unknown result file type {path.suffix!r} (csv, jsonl, json)")


def _same(cell: Any, wanted: Any) -> bool:
    """A file's cell equals a spec value: as numbers when both are, else as text."""
    try:
        return math.isclose(float(cell), float(wanted), rel_tol=0, abs_tol=1e-12)
    except (TypeError, ValueError):
        return str(cell) == str(wanted)


def _matching(rows: Sequence[Mapping[str, Any]], where: Mapping[str, Any] | None,
              name: str) -> list[Mapping[str, Any]]:
    where = dict(where or {})
    if rows:
        missing = [k for k in where if k not in rows[0]]
        if missing:
            raise SpecError(f"{name}: no column {missing} (columns: {sorted(rows[0])})")
    return [r for r in rows if all(_same(r.get(k), v) for k, v in where.items())]


def _number(row: Mapping[str, Any], column: str, name: str) -> float:
    if column not in row:
        raise SpecError(f"{name}: no column {column!r} (columns: {sorted(row)})")
    try:
        return float(row[column])
    except (TypeError, ValueError):
        raise SpecError(f"{name}: column {column!r} is not a number: {row[column]!r}") from None


def _rate(k: int, n: int) -> str:
    low, high = wilson_interval(k, n)
    return f"{100 * k / n:.1f} % [{100 * low:.1f}, {100 * high:.1f}] of {n}"


def _count(rows: Sequence[Mapping[str, Any]], m: Measure, name: str) -> tuple[int, int]:
    if "count" in m:
        return len(_matching(rows, m["count"], name)), len(rows)
    k = sum(_number(r, m["successes"], name) for r in rows)
    n = sum(_number(r, m["trials"], name) for r in rows)
    if k != int(k) or n != int(n):
        raise SpecError(f"{name}: successes and trials must be counts, got {k} / {n}")
    return int(k), int(n)


def measure_cell(folder: Path, m: Measure) -> str:
    """One measure of a claim as text: ``label value``, computed from ``folder``'s file.

    Parameters
    ----------
    folder : Path
        The result folder (``docs/results/<result>``).
    m : mapping
        One entry of a claim's ``here`` list (keys: :data:`MEASURE_KEYS`).

    Returns
    -------
    str
        ``"label 80.5 % [74.5, 85.4] of 200"`` (a rate and its Wilson 95 % interval),
        ``"label 79.3 ± 2.1 % (3 seeds)"`` (``per``: mean ± sample std of the per-group
        rates), ``"label 2.63"`` (``value``) or ``"label: no <file> yet"``.
    """
    unknown = set(m) - MEASURE_KEYS
    if unknown or "file" not in m:
        raise SpecError(f"measure {m!r}: unknown keys {sorted(unknown)} or no 'file'")
    kinds = [k for k in ("count", "successes", "value") if k in m]
    if len(kinds) != 1 or (("successes" in m) != ("trials" in m)):
        raise SpecError(f"measure {m!r}: give exactly one of count, successes+trials, value")
    label = str(m.get("label", "")).strip()
    prefix = f"{label} " if label else ""
    path = folder / m["file"]
    name = f"{folder.name}/{m['file']}"
    if not path.is_file():
        return f"{prefix}(no {m['file']} yet)"
    rows = _matching(read_rows(path, m.get("records")), m.get("where"), name)
    if not rows:
        raise SpecError(f"{name}: no row matches {m.get('where')}")
    unit = m.get("unit", "")
    if "value" in m:
        if len(rows) != 1:
            raise SpecError(f"{name}: {len(rows)} rows match {m.get('where')}, 'value' needs one")
        fmt = m.get("format", "{:g}")
        text = fmt.format(_number(rows[0], m["value"], name))
        if "std" in m:
            text += " ± " + fmt.format(_number(rows[0], m["std"], name))
        return f"{prefix}{text}{unit}"
    if "per" not in m:
        return prefix + _rate(*_count(rows, m, name))
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        if m["per"] not in r:
            raise SpecError(f"{name}: no column {m['per']!r}")
        groups.setdefault(str(r[m["per"]]), []).append(r)
    rates = [100 * k / n for k, n in (_count(g, m, name) for g in groups.values())]
    if len(rates) == 1:
        return prefix + _rate(*_count(rows, m, name))
    return (f"{prefix}{statistics.mean(rates):.1f} ± {statistics.stdev(rates):.1f} % "
            f"({len(rates)} seeds)")


def load_spec(path: Path) -> dict[str, Any]:
    """The claims spec, checked: ``invalidated`` (folder names) and ``claims`` (a list)."""
    spec = yaml.safe_load(Path(path).read_text())
    if not isinstance(spec, dict) or not isinstance(spec.get("claims"), list):
        raise SpecError(f"{path}: needs a 'claims' list")
    unknown = set(spec) - {"invalidated", "claims", "notes"}
    if unknown:
        raise SpecError(f"{path}: unknown keys {sorted(unknown)}")
    spec.setdefault("invalidated", [])
    spec.setdefault("notes", [])
    for i, claim in enumerate(spec["claims"]):
        if not isinstance(claim, dict):
            raise SpecError(f"{path}: claim {i} is not a mapping")
        missing = {"claim", "paper", "result", "command", "page", "here"} - set(claim)
        unknown = set(claim) - CLAIM_KEYS
        if missing or unknown:
            raise SpecError(f"{path}: claim {claim.get('claim', i)!r}: missing {sorted(missing)},"
                            f" unknown {sorted(unknown)}")
    return spec


def _cell(text: Any) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def render(spec: Mapping[str, Any], results_dir: Path, spec_name: str = "") -> str:
    """The Markdown page of ``spec``'s claims, numbers read from ``results_dir``."""
    invalid = set(spec.get("invalidated", []))
    lines = ["# Results: the paper's claims, reproduced here", "",
             f"<!-- generated by `snake experiment summary` from {spec_name or 'the claims spec'};"
             " edit the spec, not this page -->", "",
             "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for claim in spec["claims"]:
        folder = results_dir / claim["result"]
        if claim["result"] in invalid:
            here, verdict = INVALIDATED, "pending"
        else:
            here = "; ".join(measure_cell(folder, m) for m in claim["here"])
            verdict = claim.get("verdict", "")
        row = [claim["claim"], claim["paper"], here, f"**{verdict}**" if verdict else "",
               f"`{claim['command']}`", f"[{claim['result']}]({claim['page']})"]
        lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
    lines.append("")
    lines += [" ".join(str(n).split()) for n in spec.get("notes", [])]
    if invalid:
        lines += ["", "Being regenerated (no numbers shown): "
                  + ", ".join(f"`{name}`" for name in sorted(invalid)) + "."]
    return "\n".join(lines).rstrip() + "\n"


def generate(spec_path: Path, results_dir: Path | None = None) -> str:
    """The page for the spec at ``spec_path``; results default to the spec's folder."""
    spec_path = Path(spec_path)
    results_dir = spec_path.parent if results_dir is None else Path(results_dir)
    # named from its folder, so that the page does not depend on the working directory
    return render(load_spec(spec_path), results_dir,
                  spec_name=f"docs/{spec_path.parent.name}/{spec_path.name}")


#: The README's claims table lies between these two lines (``--readme``).
README_START = "<!-- claims table: generated by `snake experiment summary` -->"
README_END = "<!-- end of the claims table -->"


def render_readme_table(spec: Mapping[str, Any], results_page: str = "docs/results.md") -> str:
    """The README's short table: paper claim -> reproduced / not reproduced (the verdicts).

    Claims whose result folder is being regenerated read "pending"; the numbers are on
    ``results_page``; each row links its result folder's README.
    """
    invalid = set(spec.get("invalidated", []))
    lines = [f"Numbers, intervals and commands: [{results_page}]({results_page}).", "",
             "| paper claim | here | result |", "|---|---|---|"]
    for claim in spec["claims"]:
        if claim["paper"].startswith("—"):
            continue  # checks of ours, not claims of the paper
        pending = claim["result"] in invalid
        verdict = "pending: being regenerated" if pending else claim.get("verdict", "")
        cells = (claim["claim"], f"**{verdict}**" if verdict else "",
                 f"[{claim['result']}](docs/{claim['page']})")
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"


def replace_readme_table(readme: str, table: str) -> str:
    """``readme`` with the text between :data:`README_START` and :data:`README_END` replaced."""
    start, end = readme.find(README_START), readme.find(README_END)
    if start < 0 or end < start:
        raise SpecError(f"the README has no {README_START!r} ... {README_END!r} block")
    return readme[:start] + README_START + "\n" + table + readme[end:]


def _run(args: argparse.Namespace) -> int:
    try:
        text = generate(args.spec, args.results)
        outputs = {Path(args.out): text}
        if args.readme is not None:
            readme = Path(args.readme)
            outputs[readme] = replace_readme_table(
                readme.read_text(), render_readme_table(load_spec(args.spec)))
    except (SpecError, OSError, yaml.YAMLError) as exc:
        log.error("%s", exc)
        return 2
    if args.check:
        stale = [str(p) for p, t in outputs.items() if not p.is_file() or p.read_text() != t]
        if stale:
            log.error("%s not what %s gives: run snake experiment summary", ", ".join(stale),
                      args.spec)
            return 1
        return 0
    for path, content in outputs.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(content)
        log.info("wrote %s", path)
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``snake experiment summary``."""
    p = sub.add_parser("summary", help="docs/results.md: the paper's claims from the result files",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--spec", type=Path, default=Path("docs/results/claims.yml"),
                   help="claims spec (YAML)")
    p.add_argument("--results", type=Path, default=None,
                   help="folder of the result folders (default: the spec's folder)")
    p.add_argument("--out", type=Path, default=Path("docs/results.md"), help="page to write")
    p.add_argument("--readme", type=Path, default=Path("README.md"),
                   help="README whose claims table (between its two marker lines) is rewritten")
    p.add_argument("--no-readme", dest="readme", action="store_const", const=None,
                   help="leave the README alone")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 if --out or the README's table differ from what "
                        "the files give")
    p.set_defaults(func=_run)
