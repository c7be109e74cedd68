"""Smoke test of the benchmark (bench/run.py --quick): it runs end to end and its numbers agree.

No timing assertions (shared, noisy machine): only that the three solvers agree on the
seed's Fig. 1, that the homotopy's work is one number, that no seed case is a wrong
claimed convergence and that the discretisation error falls with N. casadi (the bench
extra) is required: without it this test fails, it does not skip.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SOLVERS = ("homotopy", "ipopt", "solve_bvp")


def test_casadi_is_installed() -> None:
    assert importlib.util.find_spec("casadi") is not None, (
        "casadi (homotopy_core's `bench` extra) is needed by the benchmark tests: "
        "pip install -c ros2_ws/constraints-py3XX.txt 'homotopy_core[bench]'"
    )


@functools.cache
def _quick_run(tmp: Path) -> dict:
    out = tmp / "benchmarks.md"
    proc = subprocess.run(
        [sys.executable, str(REPO / "bench" / "run.py"), "--quick", "--out", str(out), "--json", str(tmp / "r.json")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert out.is_file() and out.with_suffix(".png").is_file()
    assert "| fig1 | homotopy |" in out.read_text()
    return json.loads((tmp / "r.json").read_text())


def _result(tmp_path_factory: pytest.TempPathFactory) -> dict:
    return _quick_run(tmp_path_factory.getbasetemp() / "bench_quick")


def _fig1(data: dict) -> dict[str, dict]:
    return {r["solver"]: r for r in data["seed"] if r["case"] == "fig1"}


def test_quick_run_fig1_solvers_agree(tmp_path_factory: pytest.TempPathFactory) -> None:
    runs = _fig1(_result(tmp_path_factory))
    assert set(runs) == set(SOLVERS)
    assert all(r["converged"] and not r["wrong"] for r in runs.values())
    polished = [r["polished_cost"] for r in runs.values()]
    assert max(polished) - min(polished) <= 1e-3 * min(polished)
    # Same trapezoidal discretisation: own costs agree to 1e-3; the continuous cost is ~0.2 % lower.
    assert abs(runs["homotopy"]["cost"] - runs["ipopt"]["cost"]) <= 1e-3 * runs["ipopt"]["cost"]
    assert 0.0 < runs["homotopy"]["cost"] - runs["solve_bvp"]["cost"] <= 5e-3 * runs["solve_bvp"]["cost"]
    assert all(r["gap"] <= 1e-3 for r in runs.values())


def test_quick_run_fixed_work_and_honest_claims(tmp_path_factory: pytest.TempPathFactory) -> None:
    data = _result(tmp_path_factory)
    runs = data["seed"] + data["envelope"]
    # 20 RK4 steps always (80 linear solves), then Newton until tol within its budget of 2.
    assert {r["work"] for r in runs if r["solver"] == "homotopy"} <= {80, 81, 82}
    assert not [r for r in data["seed"] if r["wrong"]]
    for r in runs:
        if r["converged"] and not r["wrong"]:
            assert r["flown_bc_error"] <= 1e-2


def test_quick_run_plans_the_envelope_gliding_within_the_bound(tmp_path_factory: pytest.TempPathFactory) -> None:
    """The glide-mode part (issue 17): every state planned with the energy balance, its solves within the
    bound printed before solving, which the guidance's planner reports too."""
    c = _result(tmp_path_factory)["constrained"]
    assert c["glide_states"] == c["states"] and sum(c["glide_statuses"].values()) == c["states"]
    assert c["glide_statuses"].get("OK", 0) >= 0.8 * c["states"]
    assert c["glide_over_bound"] == 0 and 0 < c["glide_solves_max"] <= c["glide_bound"]
    assert c["glide_bound"] > c["bound"]  # the balance's re-solves and its replan come on top
    assert all(math.isfinite(v) and v > 0.0 for v in c["glide_ms"])


def test_quick_run_scaling_second_order(tmp_path_factory: pytest.TempPathFactory) -> None:
    data = _result(tmp_path_factory)
    ref = data["reference_cost"]
    errors = {row["nodes"]: abs(row["homotopy_cost"] - ref) / ref for row in data["scaling"]}
    assert errors[25] > 8.0 * errors[100]  # second order: 16x from N = 25 to 100
    assert all(t["text"] for t in data["targets"])


def test_quick_run_times_the_homotopy_against_the_baseline(tmp_path_factory: pytest.TempPathFactory) -> None:
    """The spread target's measure exists for the homotopy's seed cases only (the others have no baseline)."""
    data = _result(tmp_path_factory)
    for r in data["seed"]:
        value = r["p99_over_median_vs_baseline"]
        assert (math.isfinite(value) and value >= 1.0) if r["solver"] == "homotopy" else math.isnan(value), r


def test_time_calls_puts_a_baseline_call_on_each_side_of_every_call(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(REPO / "bench"))
    from harness import time_calls

    order: list[str] = []
    timing, answer = time_calls(lambda: order.append("call") or len(order), 3, lambda: order.append("base"))
    assert order == ["base", "call", "base", "call", "base", "call", "base"]
    assert answer == 6
    assert timing.n == len(timing.baseline) == 3
    assert len(timing.baseline_calls) == 4
    assert timing.block_start == [True, False, False]
    calls = timing.baseline_calls
    assert timing.baseline == [0.5 * (a + b) for a, b in zip(calls, calls[1:], strict=False)]


def test_quick_run_profiles_the_machine_at_each_call_length(tmp_path_factory: pytest.TempPathFactory) -> None:
    """One noise-profile row per loop length, the lengths in order (4x apart), each from 100+ calls."""
    rows = _result(tmp_path_factory)["noise"]
    assert len(rows) == 4
    medians = [row["median_s"] for row in rows]
    assert medians == sorted(medians) and medians[-1] > 8.0 * medians[0]
    assert all(row["calls"] >= 100 and 1.0 <= row["p95"] <= row["p99"] for row in rows)
