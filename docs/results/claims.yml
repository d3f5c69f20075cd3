# The paper's claims against this repository's result files: the spec of docs/results.md.
# Regenerate the page with `snake experiment summary` (snake.experiments.summary; format in
# its docstring). Each "here" measure names a file of docs/results/<result>/, the rows to
# count (where) and what to count; numbers are never written here. A verdict is the
# reading of the current files: revise it when a rerun changes them.

# Result folders of the simulator before compliant contact (2026-12-25) or of policies
# trained on it: shown as "being regenerated" until a rerun replaces them and its name is
# taken off this list.
invalidated:
  - headroom
  - maze-dr
  - maze-1M
  - maze-1M-kf035
  - maze-c1plus-kf035
  - maze-failure-rule
  - maze-r2-learning
  - maze-r2-learning-kf035
  - maze-r2-lr3e-4
  - r2-af-1M
  - r2-paired
  - reflex-gates
  - reflex-outcomes
  - physics-step
  - contact-traces
  - waypoints
  - waypoints-seeds
  - waypoints-seeds-dr
  - waypoints-replication
  - waypoints-replication-dr
  - waypoints-replication-seeds
  - waypoints-replication-seeds-dr
  - training
  - training-kf035
  - training-kf035-alone

notes:
  - "here: rates in % with their Wilson 95 % interval and the number of trials; a learned
    method over its training seeds as mean ± std of the seeds' rates. Nominal physics unless
    a row says Table II. Each folder's README gives its command line, settings
    (config.yml), figure and verdict; docs/README.md indexes every page; the investigations
    behind the verdicts are in docs/history/ (the page before this one:
    docs/history/results-until-2026-12-25.md)."

claims:
  - claim: "Remark 1: MPF overshoots and recovers later than AF"
    paper: "Remark 1 and its pulse test: MPF's extra input τ_a b dp/dt disturbs the output, AF's does not"
    result: af-vs-mpf
    command: snake experiment af-vs-mpf --out docs/results/af-vs-mpf
    page: results/af-vs-mpf/README.md
    verdict: reproduced
    here:
      - {label: "overshoot AF", file: remark1_summary.csv, where: {side: e, form: af}, value: mean_overshoot, format: "{:.2f}"}
      - {label: "MPF", file: remark1_summary.csv, where: {side: e, form: mpf}, value: mean_overshoot, format: "{:.2f}"}
      - {label: "recovery AF", file: remark1_summary.csv, where: {side: e, form: af}, value: mean_recovery_delay_s, format: "{:.1f}", unit: " s"}
      - {label: "MPF", file: remark1_summary.csv, where: {side: e, form: mpf}, value: mean_recovery_delay_s, format: "{:.1f}", unit: " s"}

  - claim: "Proposition 1: bias(z) linear in bias(u) and bias(p)"
    paper: "Proposition 1 (proof in the appendix): bias(z) = k_u bias(u) + k_p bias(p), k_p > k_u"
    result: bias
    command: snake experiment bias --out docs/results/bias
    page: results/bias/README.md
    verdict: reproduced (coefficients under the formula's)
    here:
      - {label: "R²", file: proposition1_summary.csv, value: r_squared, format: "{:.4f}"}
      - {label: "k_u fitted", file: proposition1_summary.csv, value: fit_u, format: "{:.3f}"}
      - {label: "formula", file: proposition1_summary.csv, value: theory_u, format: "{:.3f}"}
      - {label: "k_p fitted", file: proposition1_summary.csv, value: fit_p, format: "{:.3f}"}
      - {label: "formula", file: proposition1_summary.csv, value: theory_p, format: "{:.3f}"}

  - claim: "Maze: contact feedback beats goal tracking alone; AF beats MPF; AF-learning best"
    paper: "the training maze: AF-learning's score highest, AF-local next (\"Simulated Training and Evaluation\"; no success rate given)"
    result: maze
    command: snake experiment maze --seed 2000 --goals 300 --workers 2 --out docs/results/maze
    page: results/maze/README.md
    verdict: "not reproduced: MPF beats AF; R2 adds nothing over its reflex"
    here:
      - {label: C1, file: maze_trials.csv, where: {method: c1}, count: {outcome: success}}
      - {label: AF-local, file: maze_trials.csv, where: {method: af-local}, count: {outcome: success}}
      - {label: MPF-local, file: maze_trials.csv, where: {method: mpf-local}, count: {outcome: success}}
      - {label: AF-learning, file: maze_trials.csv, where: {method: af-learning}, count: {outcome: success}, per: policy}
      - {label: MPF-learning, file: maze_trials.csv, where: {method: mpf-learning}, count: {outcome: success}, per: policy}
      - {label: C1+, file: maze_trials.csv, where: {method: c1+}, count: {outcome: success}, per: policy}

  - claim: "Maze with Table II randomization: the same ranking"
    paper: "Table II: the ranges of domain randomization"
    result: maze-dr
    command: snake experiment maze --seed 2000 --goals 200 --dr --out docs/results/maze-dr
    page: results/maze-dr/README.md
    # the reading of the files before the model change (2026-12-25): partly (every feedback method above C1, MPF-local only beyond chance)
    verdict: to be judged on the regenerated files
    here:
      - {label: C1, file: maze_trials.csv, where: {method: c1}, count: {outcome: success}}
      - {label: AF-local, file: maze_trials.csv, where: {method: af-local}, count: {outcome: success}}
      - {label: MPF-local, file: maze_trials.csv, where: {method: mpf-local}, count: {outcome: success}}
      - {label: AF-learning, file: maze_trials.csv, where: {method: af-learning}, count: {outcome: success}, per: policy}

  - claim: "Escape: AF-local and AF-learning fastest and most stable; c has little effect"
    paper: "\"Escaping experiment\": AF methods outperform in speed and stability; c 0.2 -> 0.5 changes little"
    result: escape
    command: snake experiment escape --out docs/results/escape
    page: results/escape/README.md
    verdict: "not reproduced: only AF-learning escapes (3 / 5 at c = 0.5)"
    here:
      - {label: AF-local, file: escape_trials.csv, where: {method: af-local}, count: {success: 1}}
      - {label: AF-learning, file: escape_trials.csv, where: {method: af-learning}, count: {success: 1}}
      - {label: MPF-local, file: escape_trials.csv, where: {method: mpf-local}, count: {success: 1}}
      - {label: MPF-learning, file: escape_trials.csv, where: {method: mpf-learning}, count: {success: 1}}

  - claim: "Joint-space traces: MPF's outputs overshoot under contact"
    paper: "escape traces of each method: MPF's outputs disturbed on contact, AF's follow the reflex"
    result: contact-traces
    command: snake experiment contact-traces --out docs/results/contact-traces
    page: results/contact-traces/README.md
    # the reading of the files before the model change (2026-12-25): reproduced
    verdict: to be judged on the regenerated files
    here:
      - {label: "max |z| in contact AF-local", file: traces_summary.csv, where: {method: af-local}, value: max_abs_z_in_contact, format: "{:.2f}"}
      - {label: "MPF-local", file: traces_summary.csv, where: {method: mpf-local}, value: max_abs_z_in_contact, format: "{:.2f}"}
      - {label: "AF-learning", file: traces_summary.csv, where: {method: af-learning}, value: max_abs_z_in_contact, format: "{:.2f}"}
      - {label: "MPF-learning", file: traces_summary.csv, where: {method: mpf-learning}, value: max_abs_z_in_contact, format: "{:.2f}"}

  - claim: "Waypoints in a dense obstacle array: the AF methods reach every target"
    paper: "\"General performance of AF series methods\": AF-local and AF-learning traverse the square and the triangle (one run each)"
    result: waypoints-seeds
    command: snake experiment waypoints --seed 5000 --trials 100 --out docs/results/waypoints-seeds
    page: results/waypoints-seeds/README.md
    # the reading of the files before the model change (2026-12-25): reproduced, and contact feedback beats C1
    verdict: to be judged on the regenerated files
    here:
      - {label: C1, file: waypoints.csv, where: {method: c1}, count: {completed: 1}}
      - {label: AF-local, file: waypoints.csv, where: {method: af-local}, count: {completed: 1}}
      - {label: AF-learning, file: waypoints.csv, where: {method: af-learning}, count: {completed: 1}, per: policy}
      - {label: MPF-local, file: waypoints.csv, where: {method: mpf-local}, count: {completed: 1}}

  - claim: "Waypoints in free space: goal tracking alone completes the figures"
    paper: "C1 of the authors' earlier work (T-RO 2023) tracks the targets"
    result: waypoints-free
    command: snake experiment waypoints --methods c1 af-local af-learning --cans none --out docs/results/waypoints-free
    page: results/waypoints-free/README.md
    verdict: reproduced
    here:
      - {label: C1, file: waypoints.csv, where: {method: c1}, count: {completed: 1}}
      - {label: AF-local, file: waypoints.csv, where: {method: af-local}, count: {completed: 1}}
      - {label: AF-learning, file: waypoints.csv, where: {method: af-learning}, count: {completed: 1}}

  - claim: "Training: AF-learning scores highest and keeps improving"
    paper: "\"Training Score Comparison\": AF-learning highest, the only learner that keeps improving"
    result: training
    command: snake experiment training --runs-root runs --out docs/results/training
    page: results/training/README.md
    # the reading of the files before the model change (2026-12-25): not reproduced (AF-learning's return flat)
    verdict: to be judged on the regenerated files
    here:
      - {label: "AF-learning start", file: training_summary.csv, where: {method: af-learning}, value: initial_score_mean, format: "{:.0f}"}
      - {label: "end", file: training_summary.csv, where: {method: af-learning}, value: final_score_mean, std: final_score_std, format: "{:.0f}"}
      - {label: "MPF-learning end", file: training_summary.csv, where: {method: mpf-learning}, value: final_score_mean, std: final_score_std, format: "{:.0f}"}
      - {label: "C1+ end", file: training_summary.csv, where: {method: c1+}, value: final_score_mean, std: final_score_std, format: "{:.0f}"}

  - claim: "Headroom for R2: fixed feedback rules against C1 alone (maze, level 0)"
    paper: "— (not measured in the paper)"
    result: headroom
    command: snake experiment headroom --goals 100 --levels 0 2 4 --out docs/results/headroom
    page: results/headroom/README.md
    verdict: no fixed rule beats C1; the per-goal oracle does
    here:
      - {label: C1 alone, file: headroom_summary.csv, where: {level: 0, behaviour: none}, successes: successes, trials: goals}
      - {label: reflex, file: headroom_summary.csv, where: {level: 0, behaviour: reflex}, successes: successes, trials: goals}
      - {label: oracle, file: headroom_summary.csv, where: {level: 0, behaviour: oracle}, successes: successes, trials: goals}

  - claim: "C1 (PPOC over K_f options) at the robot's gait: level 11 >= 95 %, level 12 >= 90 %"
    paper: "C1 of the authors' earlier work tracks goals with the PPOC option-critic; the robot moves at 0.12-0.14 m/s"
    result: c1-gait
    command: snake train c1 --seed 0 --steps 196608 --level 10 --eval-every 49152 --eval-goals 100 --eval-workers 2
    page: results/c1-gait/README.md
    verdict: "shipped seed meets both; the gain over the clone is within the seed spread"
    here:
      - {label: "shipped, level 11", file: best_s0_L11.json, records: trials, count: {outcome: success}}
      - {label: "level 12", file: best_s0_L12.json, records: trials, count: {outcome: success}}
      - {label: "its clone, level 11", file: clone_s0_L11.json, records: trials, count: {outcome: success}}
      - {label: "level 12", file: clone_s0_L12.json, records: trials, count: {outcome: success}}

  - claim: "Feedback scale: the gain on p chosen in closed loop"
    paper: "p enters the CPG at scale 1"
    result: feedback-scale
    command: snake experiment feedback-scale --workers 2 --out docs/results/feedback-scale
    page: results/feedback-scale/README.md
    verdict: "0.2 chosen; the paper's 1 reaches the fewest validation goals"
    here:
      - {label: C1 alone, file: feedback_scale_summary.csv, where: {form: none, level: all}, successes: successes, trials: goals}
      - {label: "reflex AF at 0.2", file: feedback_scale_summary.csv, where: {form: af, level: all, gain: "0.2"}, successes: successes, trials: goals}
      - {label: "MPF at 0.2", file: feedback_scale_summary.csv, where: {form: mpf, level: all, gain: "0.2"}, successes: successes, trials: goals}
      - {label: "AF at 1", file: feedback_scale_summary.csv, where: {form: af, level: all, gain: "1"}, successes: successes, trials: goals}
      - {label: "MPF at 1", file: feedback_scale_summary.csv, where: {form: mpf, level: all, gain: "1"}, successes: successes, trials: goals}
      - {label: "per-goal oracle of C1, AF, MPF at 0.2", file: feedback_scale_summary.csv, where: {form: oracle, level: all}, successes: successes, trials: goals}

  - claim: "The simulator does not blow up (body speed over 2 m/s)"
    paper: "— (a check of the model)"
    result: stability
    command: snake experiment stability --out docs/results/stability
    page: results/stability/README.md
    verdict: "nominal physics: none; Table II: free-space flailing"
    here:
      - {label: nominal, file: stability_summary.csv, where: {physics: nominal}, successes: blow_ups, trials: trials}
      - {label: Table II, file: stability_summary.csv, where: {physics: dr}, successes: blow_ups, trials: trials}

  - claim: "The model's free gait moves at the robot's speed"
    paper: "the robot's free serpentine 0.12-0.14 m/s (T-RO 2023)"
    result: envelope
    command: snake envelope --out docs/results/envelope
    page: results/envelope/README.md
    verdict: "in the band ± 15 % at K_f 0.5-0.75"
    here:
      - {label: "K_f 0.5", file: envelope.json, records: speed_vs_kf, where: {kf: 0.5}, value: speed_mps, format: "{:.3f}", unit: " m/s"}
      - {label: "K_f 0.75", file: envelope.json, records: speed_vs_kf, where: {kf: 0.75}, value: speed_mps, format: "{:.3f}", unit: " m/s"}
