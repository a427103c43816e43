"""benchmarks.nlp.solvers: the table and the verdict built from measured rows (no solve)."""

from __future__ import annotations

from benchmarks.nlp.solvers import render_markdown, verdict


def _row(case: str, solver: str, seconds: float, objective: float, ok: bool = True) -> dict:
    return {
        "case": case,
        "solver": solver,
        "seconds": seconds,
        "iterations": 30,
        "status": "Solve_Succeeded" if ok else "1",
        "success": ok,
        "objective": objective,
        "worst_ratio": 1.0,
        "speedup": 0.4 / seconds,
        "objective_rel_diff": abs(objective - 2.0) / 2.0,
    }


ROWS = [
    _row("a: 4 wp, time", "ipopt", 0.4, 2.0),
    _row("a: 4 wp, time", "fast", 0.2, 2.0),
    _row("a: 4 wp, time", "wrong", 0.1, 2.5),
    _row("b: eq. 30, effort 2 s", "ipopt", 0.4, 2.0),
    _row("b: eq. 30, effort 2 s", "fast", 0.25, 2.0 * (1 + 5e-7)),
    _row("b: eq. 30, effort 2 s", "wrong", 0.1, 2.0),
    _row("c1: 3 wp, time", "ipopt", 0.4, 2.0),
    _row("c1: 3 wp, time", "fast", 0.8, 2.0),
    _row("c1: 3 wp, time", "wrong", 0.1, 2.0, ok=False),
    {"case": "c1: 3 wp, time", "solver": "madnlp", "status": "unavailable"},
]


def test_verdict_needs_both_speedups_the_same_optimum_and_every_problem_solved() -> None:
    found = verdict(ROWS)
    assert found["fast"]["robust"] and found["fast"]["replaces_ipopt"]
    assert found["fast"]["speedup_a"] == 2.0 and found["fast"]["speedup_b"] == 1.6
    assert found["wrong"] == {
        "robust": False,
        "solved": 2,
        "same_optimum": 2,
        "problems": 3,
        "speedup_a": 4.0,
        "speedup_b": 4.0,
        "replaces_ipopt": False,
    }
    assert not found["madnlp"]["robust"] and found["madnlp"]["solved"] == 0


def test_table_has_one_line_per_row_with_the_measured_numbers() -> None:
    lines = render_markdown({"rows": ROWS}).splitlines()
    assert len(lines) == 2 + len(ROWS)
    assert lines[3] == (
        "| a: 4 wp, time | fast | 0.200 | 2.00x | 30 | Solve_Succeeded | 2 | 0.0e+00 | 1.0000000 |"
    )
    assert lines[4].split(" | ")[7] == "2.5e-01"  # the wrong optimum's relative difference
    assert lines[-1] == "| c1: 3 wp, time | madnlp | - | - | - | unavailable | - | - | - |"
