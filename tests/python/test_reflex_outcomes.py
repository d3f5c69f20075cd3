"""tools/reflex_outcomes.py: paired maze outcomes of C1, the AF reflex and its mirror."""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
import pytest

import snake
from snake.control.registry import policy_path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import reflex_outcomes


def test_contact_events_merge_short_gaps_only() -> None:
    touch = np.zeros(30, bool)
    touch[[1, 2, 10, 12, 19, 26]] = True
    # 10 and 12: one untouched step between -> one event; 12 -> 19: 6 untouched steps,
    # still the same event (EVENT_GAP 6); 19 -> 26 likewise; 2 -> 10: 7 -> a new event
    assert reflex_outcomes.contact_events(touch) == [(1, 2), (10, 26)]
    assert reflex_outcomes.contact_events(touch, gap=0) == [(1, 2), (10, 10), (12, 12),
                                                            (19, 19), (26, 26)]
    assert reflex_outcomes.contact_events(np.zeros(5, bool)) == []


def test_the_mirrored_reflex_swaps_the_sides_of_the_same_contact() -> None:
    # maze seed 2000 with the shipped C1: the first sensor contact comes at step 52
    # (1.73 s on the 2026-12-23 host); until then the reflex is silent, so both envs run
    # the same steps and measure the same N. The next step's p is the reflex of that N
    # (info's p is what the step applied, computed from the N measured before it)
    runs = {}
    for variant in ("af-local", "af-mirrored"):
        controller, env = reflex_outcomes.make_variant(variant, str(policy_path("c1")))
        obs, info = env.reset(seed=2000)
        controller.reset(2000)
        for _ in range(300):
            obs, _, terminated, truncated, info = env.step(controller.act(obs, info))
            if np.any(info["contact"] != 0):
                break
        contact, time = np.array(info["contact"]), float(info["time"])
        obs, _, terminated, truncated, info = env.step(controller.act(obs, info))
        assert not (terminated or truncated)
        runs[variant] = (contact, info["feedback_p_e"].copy(), info["feedback_p_f"].copy(),
                         time)
        env.close()
    n_plain, pe_plain, pf_plain, t_plain = runs["af-local"]
    n_mirror, pe_mirror, pf_mirror, t_mirror = runs["af-mirrored"]
    assert t_plain == t_mirror and np.array_equal(n_plain, n_mirror)
    assert np.any(pe_plain + pf_plain > 0)  # the reflex fired on this step
    np.testing.assert_array_equal(pe_mirror, pf_plain)
    np.testing.assert_array_equal(pf_mirror, pe_plain)


def test_summary_pairs_each_variant_with_c1_on_the_same_goals() -> None:
    def row(variant, seed, outcome, events, time=10.0):
        return {"c1": "new", "variant": variant, "seed": seed, "outcome": outcome,
                "contact_events": events, "time_s": time, "path_m": 1.5}

    rows = [row("c1", 0, "success", 2), row("c1", 1, "jammed", 4), row("c1", 2, "jammed", 4),
            row("c1", 3, "success", 1),
            row("af-local", 0, "jammed", 5), row("af-local", 1, "success", 3),
            row("af-local", 2, "jammed", 2), row("af-local", 3, "success", 1, time=10.5)]
    by_variant = {s["variant"]: s for s in reflex_outcomes.summarize(rows)}
    assert by_variant["c1"]["jams_per_event"] == round(2 / 11, 4)  # rounded for the log
    af = by_variant["af-local"]
    assert (af["successes"], af["jammed"], af["rescued"], af["lost"]) == (2, 2, 1, 1)
    assert (af["c1_failures"], af["c1_successes"]) == (2, 2)
    # goals 0, 1 (other outcome) and 3 (same outcome, other end time) diverged; goal 2 ran
    # C1's trial (same outcome, time and path)
    assert af["diverged"] == 3


def test_cli_writes_one_row_per_trial(tmp_path) -> None:
    out = tmp_path / "trials.csv"
    # 2 goals of at most 60 steps (2 s): the first contact of seed 2000 comes at 1.73 s
    assert reflex_outcomes.main(["--c1", f"new={policy_path('c1')}", "--variants", "c1",
                                 "af-local", "--goals", "2", "--max-steps", "60",
                                 "--csv", str(out)]) == 0
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["variant"], r["seed"]) for r in rows] == [
        ("c1", "2000"), ("c1", "2001"), ("af-local", "2000"), ("af-local", "2001")]
    assert all(r["outcome"] == "timeout" and float(r["time_s"]) == pytest.approx(2.0)
               for r in rows)
    # no feedback without the reflex; with it, a step applies the reflex of the N measured
    # before it, so feedback steps trail contact steps by at most one (the trial's last)
    assert all(int(r["feedback_steps"]) == 0 for r in rows if r["variant"] == "c1")
    assert all(int(r["feedback_steps"]) <= int(r["contact_steps"]) for r in rows)
    assert any(int(r["feedback_steps"]) > 0 for r in rows if r["variant"] == "af-local")


def test_a_bad_c1_spec_is_refused(capsys) -> None:
    with pytest.raises(SystemExit):
        reflex_outcomes.main(["--c1", "no-equals-sign"])
    assert "LABEL=FILE" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["--c1", "x=missing.safetensors"], "does not exist"),
    (["--c1", f"x={Path(__file__).resolve().parents[2] / 'README.md'}"], "a policy file is"),
    (["--goals", "0"], "--goals"),
])
def test_bad_input_is_one_error_line_before_any_trial(argv, message, capsys, tmp_path) -> None:
    out = tmp_path / "trials.csv"
    argv = argv if argv[0] == "--c1" else ["--c1", f"new={policy_path('c1')}", *argv]
    with pytest.raises(SystemExit) as exc:
        reflex_outcomes.main([*argv, "--csv", str(out)])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()  # nothing written


def test_an_unwritable_csv_is_refused_before_any_trial(capsys, tmp_path) -> None:
    with pytest.raises(SystemExit):
        reflex_outcomes.main(["--c1", f"new={policy_path('c1')}",
                              "--csv", str(tmp_path / "no-such-dir" / "trials.csv")])
    assert "does not exist" in capsys.readouterr().err


def _run(env, controller, seed: int, steps: int, stall: bool = False) -> list[dict]:
    """Per step of one maze trial: the state before the step and the feedback it applied."""
    obs, info = env.reset(seed=seed)
    controller.reset(seed)
    rows = []
    for _ in range(steps):
        before = {"contact": np.array(env.contact),
                  "links": np.asarray(snake.link_contact_triggered(
                      env.sigma_left, env.sigma_right, 0.0), bool),
                  "reflex": snake.local_reflex(env.contact),
                  "stalled": env.stalled() if stall else None}
        obs, _, terminated, truncated, info = env.step(controller.act(obs, info))
        rows.append({**before, "p_e": info["feedback_p_e"].copy(),
                     "p_f": info["feedback_p_f"].copy(),
                     "engaged": env.engaged.copy() if stall else None})
        if terminated or truncated:
            break
    return rows


def _trace(variant: str, param, steps: int = 300, seed: int = 2000) -> list[dict]:
    """:func:`_run` of maze seed ``seed`` in a fresh env of ``variant``."""
    controller, env = reflex_outcomes.make_variant(variant, str(policy_path("c1")), param)
    try:
        return _run(env, controller, seed, steps, stall=variant == "af-stalled")
    finally:
        env.close()


def _run_lengths(flags: np.ndarray) -> np.ndarray:
    """Per column of a (steps, k) bool array: consecutive True steps up to each step."""
    runs = np.zeros(flags.shape, int)
    for t in range(len(flags)):
        runs[t] = np.where(flags[t], (runs[t - 1] if t else 0) + 1, 0)
    return runs


def test_the_persistent_reflex_feeds_a_link_only_after_hold_steps_of_its_contact() -> None:
    hold = 3
    rows = _trace("af-persistent", hold)
    links = np.array([r["links"] for r in rows])
    fed = np.array([(r["p_e"] + r["p_f"]) > 0 for r in rows])
    reflex_fed = np.array([(r["reflex"][0] + r["reflex"][1]) > 0 for r in rows])
    assert fed.any()  # seed 2000 touches the cans in its first 10 s
    # fed exactly where the plain reflex feeds and the link's contact has lasted hold steps
    # (from the hold-th touching step on: a wait of hold - 1 steps)
    np.testing.assert_array_equal(fed, reflex_fed & (_run_lengths(links) >= hold))
    assert (reflex_fed & ~fed).any()  # it does hold back: contacts shorter than hold
    for step, link in np.argwhere(fed):  # and where it feeds, it is the paper's reflex
        assert rows[step]["p_e"][link] == rows[step]["reflex"][0][link]
        assert rows[step]["p_f"][link] == rows[step]["reflex"][1][link]


def test_the_stalled_reflex_engages_only_in_a_stall_and_holds_to_the_contact_end() -> None:
    rows = _trace("af-stalled", (9, 0.01))
    links = np.array([r["links"] for r in rows])
    engaged = np.array([r["engaged"] for r in rows])
    stalled = np.array([r["stalled"] for r in rows])
    # seed 2000 stalls against a can in its first 10 s (35 fed steps on the 2026-12-23 host)
    assert engaged.any() and (links & ~engaged).any()  # and holds back outside a stall
    # a link engages on its contact in a stall and stays engaged while that contact lasts
    previous = np.vstack([np.zeros((1, 4), bool), engaged[:-1]])
    np.testing.assert_array_equal(engaged, links & (previous | stalled[:, None]))
    assert (engaged & previous & ~stalled[:, None]).any()  # the latch was used
    for r, on in zip(rows, engaged, strict=True):  # fed: the reflex where engaged, else 0
        np.testing.assert_array_equal(r["p_e"], np.where(on, r["reflex"][0], 0.0))
        np.testing.assert_array_equal(r["p_f"], np.where(on, r["reflex"][1], 0.0))


@pytest.mark.parametrize("variant, param", [("af-persistent", 3), ("af-stalled", (9, 0.01)),
                                            ("c1-nudged", 0.01)])
def test_a_reset_clears_the_gate(variant, param) -> None:
    # seed 2001 run first in the same env must leave no state behind for seed 2000
    controller, env = reflex_outcomes.make_variant(variant, str(policy_path("c1")), param)
    try:
        _run(env, controller, 2001, 200, stall=variant == "af-stalled")
        reused = _run(env, controller, 2000, 150, stall=variant == "af-stalled")
    finally:
        env.close()
    fresh = _trace(variant, param, 150)
    assert len(reused) == len(fresh)
    assert any(np.any(r["p_e"]) for r in fresh)  # the gate acted within the compared steps
    for a, b in zip(reused, fresh, strict=True):
        np.testing.assert_array_equal(a["p_e"], b["p_e"])
        np.testing.assert_array_equal(a["p_f"], b["p_f"])


def test_the_nudge_is_one_small_step_after_the_first_contact() -> None:
    rows = _trace("c1-nudged", 0.01)
    fed = [k for k, r in enumerate(rows) if np.any(r["p_e"]) or np.any(r["p_f"])]
    first_contact = next(k for k, r in enumerate(rows) if np.any(r["contact"] != 0))
    assert fed == [first_contact]
    np.testing.assert_array_equal(rows[first_contact]["p_e"], np.full(4, 0.01))
    np.testing.assert_array_equal(rows[first_contact]["p_f"], np.zeros(4))


@pytest.mark.parametrize("text", ["9", "0:0.01", "9:0", "9:x", "9:nan"])
def test_a_bad_stall_spec_is_refused(text) -> None:
    with pytest.raises(argparse.ArgumentTypeError):
        reflex_outcomes.stall_spec(text)
    assert reflex_outcomes.stall_spec("15:0.02") == (15, 0.02)


def test_the_mpf_variant_is_the_mpf_reflex() -> None:
    controller, env = reflex_outcomes.make_variant("mpf-local", str(policy_path("c1")))
    try:
        assert (controller.method, env.config.feedback, env.feedback_owner) == (
            "mpf-local", "mpf", "local")
    finally:
        env.close()


def test_gated_variants_are_named_by_their_parameters(tmp_path) -> None:
    out = tmp_path / "trials.csv"
    assert reflex_outcomes.main(["--c1", f"new={policy_path('c1')}", "--variants",
                                 "af-persistent", "af-stalled", "--hold-steps", "3", "6",
                                 "--stall", "9:0.01", "--goals", "1", "--max-steps", "10",
                                 "--csv", str(out)]) == 0
    with out.open() as fh:
        assert [r["variant"] for r in csv.DictReader(fh)] == [
            "af-persistent-3", "af-persistent-6", "af-stalled-9-0.01"]
