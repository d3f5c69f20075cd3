"""``snake experiment summary``: the claims table counted from result files.

A tiny result folder with known counts; the generated row must carry the rates and the
Wilson 95 % intervals computed by hand below (not by the code under test).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from snake.cli import main
from snake.experiments.summary import (
    INVALIDATED,
    README_END,
    README_START,
    SpecError,
    generate,
    load_spec,
    measure_cell,
    read_rows,
    render_readme_table,
    replace_readme_table,
)

Z = 1.959964  # the normal quantile of a two-sided 95 % interval


def _wilson(k: int, n: int) -> tuple[float, float]:
    """Wilson score interval, written out from its formula for the expected values."""
    p = k / n
    denom = 1 + Z * Z / n
    centre = (p + Z * Z / (2 * n)) / denom
    half = Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n)) / denom
    return centre - half, centre + half


def _write_csv(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


@pytest.fixture
def results(tmp_path: Path) -> Path:
    """docs/results-like folder: a maze (trials, summary), an escape being regenerated."""
    root = tmp_path / "results"
    trials = []
    # c1: 7 of 10 succeed; af-learning: 3 seeds with 5, 7 and 9 of 10
    for i in range(10):
        trials.append({"method": "c1", "policy": "shipped", "seed": 2000 + i,
                       "outcome": "success" if i < 7 else "jammed", "time_s": 10.0})
    for s, k in enumerate((5, 7, 9)):
        for i in range(10):
            trials.append({"method": "af-learning", "policy": f"runs/r2_af_seed{s}/x.zip",
                           "seed": 2000 + i, "outcome": "success" if i < k else "timeout",
                           "time_s": 12.0})
    _write_csv(root / "maze" / "maze_trials.csv", trials)
    # summary rows: 161 of 200 over two rows of one method (120/150 + 41/50)
    _write_csv(root / "maze" / "maze_summary.csv", [
        {"method": "mpf-local", "part": "a", "successes": 120, "goals": 150, "overshoot": 2.633},
        {"method": "mpf-local", "part": "b", "successes": 41, "goals": 50, "overshoot": 0.25}])
    _write_csv(root / "escape" / "escape_trials.csv",
               [{"method": "af-local", "success": 1}])
    (root / "envelope").mkdir()
    (root / "envelope" / "envelope.json").write_text(json.dumps(
        {"free_speed_mps": 0.1555, "speed_vs_kf": [{"kf": 0.5, "speed_mps": 0.1555},
                                                   {"kf": 0.75, "speed_mps": 0.1183}]}))
    spec = root / "claims.yml"
    spec.write_text("""
invalidated: [escape]
notes: ["Rates with Wilson 95 % intervals."]
claims:
  - claim: "Maze: feedback beats C1"
    paper: "AF-learning best"
    result: maze
    command: snake experiment maze --out docs/results/maze
    page: results/maze/README.md
    verdict: not reproduced
    here:
      - {label: C1, file: maze_trials.csv, where: {method: c1}, count: {outcome: success}}
      - {label: AF-learning, file: maze_trials.csv, where: {method: af-learning},
         count: {outcome: success}, per: policy}
      - {label: AF-learning pooled, file: maze_trials.csv, where: {method: af-learning},
         count: {outcome: success}}
      - {label: MPF-local, file: maze_summary.csv, where: {method: mpf-local},
         successes: successes, trials: goals}
      - {label: overshoot, file: maze_summary.csv, where: {part: a}, value: overshoot,
         format: "{:.2f}"}
  - claim: "Escape: AF fastest"
    paper: "Fig. 9"
    result: escape
    command: snake experiment escape --out docs/results/escape
    page: results/escape/README.md
    verdict: reproduced
    here:
      - {label: AF-local, file: escape_trials.csv, where: {method: af-local}, count: {success: 1}}
  - claim: "Free speed"
    paper: "0.12-0.14 m/s"
    result: envelope
    command: snake envelope --out docs/results/envelope
    page: results/envelope/README.md
    here:
      - {label: K_f 0.75, file: envelope.json, records: speed_vs_kf, where: {kf: 0.75},
         value: speed_mps, format: "{:.3f}", unit: " m/s"}
      - {label: free, file: envelope.json, value: free_speed_mps, format: "{:.2f}"}
      - {label: C1, file: waypoints.csv, count: {completed: 1}}
""")
    return root


def _row(page: str, claim: str) -> list[str]:
    line = next(x for x in page.splitlines() if x.startswith(f"| {claim} |"))
    return [c.strip() for c in line.strip("|").split(" | ")]


def test_rows_carry_hand_computed_rates_and_wilson_intervals(results):
    page = generate(results / "claims.yml")
    _, paper, here, verdict, command, link = _row(page, "Maze: feedback beats C1")
    assert (paper, verdict, command) == ("AF-learning best", "**not reproduced**",
                                         "`snake experiment maze --out docs/results/maze`")
    assert link == "[maze](results/maze/README.md)"
    parts = here.split("; ")
    low, high = _wilson(7, 10)  # 0.3968, 0.8922
    assert parts[0] == f"C1 70.0 % [{100 * low:.1f}, {100 * high:.1f}] of 10"
    assert parts[0] == "C1 70.0 % [39.7, 89.2] of 10"
    # seeds 50, 70, 90 %: mean 70, sample std 20
    assert parts[1] == "AF-learning 70.0 ± 20.0 % (3 seeds)"
    low, high = _wilson(21, 30)
    assert parts[2] == f"AF-learning pooled 70.0 % [{100 * low:.1f}, {100 * high:.1f}] of 30"
    low, high = _wilson(161, 200)  # the interval maze_summary.csv writes: 0.7446, 0.8539
    assert (round(low, 4), round(high, 4)) == (0.7446, 0.8539)
    assert parts[3] == "MPF-local 80.5 % [74.5, 85.4] of 200"
    assert parts[4] == "overshoot 2.63"


def test_invalidated_and_missing_results_show_no_numbers(results):
    page = generate(results / "claims.yml")
    _, _, here, verdict, _, _ = _row(page, "Escape: AF fastest")
    assert (here, verdict) == (INVALIDATED, "**pending**")
    assert "Being regenerated (no numbers shown): `escape`." in page
    _, _, here, verdict, _, _ = _row(page, "Free speed")
    assert here == "K_f 0.75 0.118 m/s; free 0.16; C1 (no waypoints.csv yet)"
    assert verdict == ""
    assert "Rates with Wilson 95 % intervals." in page


def test_a_replaced_result_folder_changes_the_row(results):
    before = generate(results / "claims.yml")
    with (results / "maze" / "maze_trials.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        if r["method"] == "c1":
            r["outcome"] = "success"
    _write_csv(results / "maze" / "maze_trials.csv", rows)
    after = generate(results / "claims.yml")
    low, _ = _wilson(10, 10)
    assert f"C1 100.0 % [{100 * low:.1f}, 100.0] of 10" in after and after != before


@pytest.mark.parametrize("measure, message", [
    ({"label": "x", "file": "maze_trials.csv", "where": {"methd": "c1"},
      "count": {"outcome": "success"}}, "no column ['methd']"),
    ({"label": "x", "file": "maze_trials.csv", "where": {"method": "c9"},
      "count": {"outcome": "success"}}, "no row matches"),
    ({"label": "x", "file": "maze_trials.csv", "where": {"method": "c1"},
      "value": "time_s"}, "10 rows match"),
    ({"label": "x", "file": "maze_trials.csv", "count": {"outcome": "success"},
      "value": "time_s"}, "exactly one of"),
    ({"label": "x", "file": "maze_trials.csv", "colour": "red"}, "unknown keys ['colour']"),
])
def test_bad_measures_are_one_clear_error(results, measure, message):
    with pytest.raises(SpecError, match=message.replace("[", r"\[").replace("]", r"\]")):
        measure_cell(results / "maze", measure)


def test_readme_table_gives_verdicts_and_pending(results):
    table = render_readme_table(load_spec(results / "claims.yml"))
    rows = [r for r in table.splitlines() if r.startswith("| ")][1:]
    assert rows == [
        "| Maze: feedback beats C1 | **not reproduced** | [maze](docs/results/maze/README.md) |",
        "| Escape: AF fastest | **pending: being regenerated** "
        "| [escape](docs/results/escape/README.md) |",
        "| Free speed |  | [envelope](docs/results/envelope/README.md) |"]
    readme = f"# x\n\nintro\n{README_START}\nold\n{README_END}\nrest\n"
    assert replace_readme_table(readme, table) == \
        f"# x\n\nintro\n{README_START}\n{table}{README_END}\nrest\n"
    with pytest.raises(SpecError, match=r"no .* block"):
        replace_readme_table("# x\n", table)


def test_command_writes_and_checks_the_page_and_the_readme(results, tmp_path):
    out = tmp_path / "results.md"
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n{README_START}\n{README_END}\n")
    spec = results / "claims.yml"
    argv = ["experiment", "summary", "--spec", str(spec), "--out", str(out),
            "--readme", str(readme)]
    assert main([*argv, "--check"]) == 1
    assert main(argv) == 0
    assert out.read_text() == generate(spec)
    assert "**not reproduced**" in readme.read_text()
    assert main([*argv, "--check"]) == 0
    out.write_text(out.read_text().replace("70.0", "71.0"))
    assert main([*argv, "--check"]) == 1
    assert main(argv) == 0
    readme.write_text(readme.read_text().replace("not reproduced", "reproduced"))
    assert main([*argv, "--check"]) == 1
    # --no-readme: the page only; a README without the block is an error, not a silent skip
    readme.write_text("# x\n")
    assert main([*argv[:-2], "--no-readme", "--check"]) == 0
    assert main(argv) == 2


def test_eval_json_trials_are_records(tmp_path):
    """``snake eval --json`` writes a list of one summary; its trials count as the records."""
    path = tmp_path / "eval.json"
    trials = [{"seed": 7000 + i, "outcome": o} for i, o in
              enumerate(["success", "backward", "success", "success"])]
    path.write_text(json.dumps([{"method": "c1", "episodes": 4, "trials": trials}]))
    assert read_rows(path, "trials") == trials
    assert read_rows(path)[0]["method"] == "c1"  # without records: the summaries
    m = {"label": "C1", "file": "eval.json", "records": "trials", "count": {"outcome": "success"}}
    low, high = _wilson(3, 4)
    assert measure_cell(tmp_path, m) == f"C1 75.0 % [{100 * low:.1f}, {100 * high:.1f}] of 4"
