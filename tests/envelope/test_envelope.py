"""The envelope sweep (homotopy_guidance.envelope) on real Dask LocalClusters: runs, reproducible, resumable.

Two module clusters (1 and 2 worker processes, one thread each) are shared through ``--scheduler``;
one test lets the CLI start its own LocalCluster. Per-state results must not depend on the number
of workers or the chunking; an interrupted sweep (``--stop-after-chunks``, and a real SIGINT to a
child process) resumed gives the uninterrupted counts. The verifier as the tool uses it must reject
corrupted plans, and the feasibility bounds must label known states right, pluggable by name.
"""

from __future__ import annotations

import json
import logging
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
from envelope_helpers import envelope_state

from homotopy_guidance import envelope
from homotopy_guidance.envelope import (
    DIMENSIONS,
    EXIT_FALSE_OK,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    BoundResult,
    EnvelopeState,
    Label,
    SweepSpec,
    comparable,
    label_for,
    outcome,
    plan_state,
    run_chunk,
)

STATES = 60
SIGINT_STATES = 1000
COUNT_KEYS = ("labels", "coverage", "false_ok", "outcomes", "sources")
"""Summary entries that must be equal for equal sweeps (no timing in them)."""
SIGINT_WAIT = 60.0
"""s for the child to record its first chunk."""


@pytest.fixture(scope="module")
def clusters():
    """{workers: scheduler address} of a 1-worker and a 2-worker LocalCluster (processes, one thread each)."""
    from dask.distributed import Client, LocalCluster

    made, addresses = [], {}
    try:
        for n in (1, 2):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=envelope.LOCAL_HTTP)
            made.append(cluster)
            with Client(cluster) as client:
                assert len(client.scheduler_info()["workers"]) == n
            addresses[n] = cluster.scheduler_address
        yield addresses
    finally:
        for cluster in made:
            cluster.close()


def _args(tmp: Path, name: str, *extra: str) -> list[str]:
    return ["--states", str(STATES), "--json", str(tmp / f"{name}.json"), "--quiet", *extra]


def _records(path: Path) -> list[dict]:
    """Every record of a results file, by id."""
    lines = path.read_text().splitlines()[1:]
    return comparable([r for line in lines for r in json.loads(line)["records"]])


def _summary(tmp: Path, name: str) -> dict:
    return json.loads((tmp / f"{name}.json").read_text())


def _counts(summary: dict) -> dict:
    return {k: summary[k] for k in COUNT_KEYS}


def _sweep(tmp: Path, name: str, *extra: str) -> dict:
    rc = envelope.main(_args(tmp, name, *extra))
    summary = _summary(tmp, name)
    assert rc == (EXIT_FALSE_OK if summary["false_ok"]["count"] else 0)
    return summary


@pytest.fixture(scope="module")
def reference(clusters, tmp_path_factory) -> tuple[Path, dict]:
    """The uninterrupted 60-state sweep on 2 workers, chunks of 10: (its directory, summary)."""
    tmp = tmp_path_factory.mktemp("reference")
    return tmp, _sweep(tmp, "ref", "--scheduler", clusters[2], "--chunk-size", "10")


# ------------------------------------------------------------------------------ Dask
def test_cli_starts_a_local_cluster_and_writes_the_report(tmp_path, capsys) -> None:
    summary = _sweep(tmp_path, "own", "--workers", "2", "--chunk-size", "20", "--report", str(tmp_path / "e.md"))
    assert summary["states"] == STATES and sum(summary["labels"].values()) == STATES
    assert summary["run"]["cluster"] == "LocalCluster" and summary["run"]["throughput"]["cores"] == 2
    report = (tmp_path / "e.md").read_text()
    assert report.startswith("# Envelope certification sweep") and "Wilson" in report
    for name in ("maps", "margin"):
        assert (tmp_path / f"e_{name}.png").stat().st_size > 10_000
    assert "coverage of feasible states" in capsys.readouterr().out


def test_results_do_not_depend_on_workers_or_chunks(clusters, reference, tmp_path) -> None:
    ref_dir, ref = reference
    one = _sweep(tmp_path, "one", "--scheduler", clusters[1], "--chunk-size", "7")
    two = _sweep(tmp_path, "two", "--scheduler", clusters[2], "--chunk-size", "25")
    expected = _records(ref_dir / "ref.results.jsonl")
    assert len(expected) == STATES
    assert _records(tmp_path / "one.results.jsonl") == expected
    assert _records(tmp_path / "two.results.jsonl") == expected
    assert _counts(one) == _counts(two) == _counts(ref)
    # and the same as planning the states in this process, without Dask
    assert comparable(run_chunk(SweepSpec(states=STATES), range(STATES))) == expected


def test_resume_after_a_stop_gives_the_uninterrupted_counts(clusters, reference, tmp_path, capsys) -> None:
    ref_dir, ref = reference
    args = _args(tmp_path, "cut", "--scheduler", clusters[2], "--chunk-size", "10")
    assert envelope.main([*args, "--stop-after-chunks", "2"]) == EXIT_INTERRUPTED
    assert "--resume" in capsys.readouterr().err
    results = tmp_path / "cut.results.jsonl"
    assert len(_records(results)) == 20 and not (tmp_path / "cut.json").exists()
    with results.open("a") as f:
        f.write('{"records": [{"id": 59, "sta')  # a line cut short by a kill: ignored
    assert envelope.main([*args, "--resume"]) in (0, EXIT_FALSE_OK)
    assert _records(results) == _records(ref_dir / "ref.results.jsonl")
    assert _counts(_summary(tmp_path, "cut")) == _counts(ref)
    # resuming a finished sweep plans nothing and reports the same
    assert envelope.main([*args, "--resume"]) in (0, EXIT_FALSE_OK)
    again = _summary(tmp_path, "cut")
    assert again["run"]["throughput"]["plans"] == 0 and _counts(again) == _counts(ref)


def _callback_error(error: Exception, callback: str) -> logging.LogRecord:
    """The record tornado's IOLoop logs for a callback that raised ``error``."""
    try:
        raise error
    except Exception:
        info = sys.exc_info()
    return logging.LogRecord("tornado.application", logging.ERROR, "ioloop.py", 756, "Exception in callback %r",
                             (callback,), info)


def test_only_the_ctrl_c_error_of_distributed_sync_is_dropped_from_the_log() -> None:
    """distributed's sync() cancels on a Ctrl-C a future it may not have made yet (NameError in its cancel
    callback, logged with a traceback by tornado: seen in the SIGINT test below); any other error is kept."""
    drop = envelope._UnmadeFutureCancel()
    cancel = "functools.partial(<function sync.<locals>.cancel at 0x7f4bddea53a0>)"
    unmade = NameError("cannot access free variable 'future' where it is not associated with a value")
    assert not drop.filter(_callback_error(unmade, cancel))
    assert drop.filter(_callback_error(ValueError("other"), cancel))
    assert drop.filter(_callback_error(unmade, "functools.partial(<function f at 0x7f>)"))
    assert drop.filter(logging.LogRecord("tornado.application", logging.ERROR, "x.py", 1, cancel, (), None))


def test_sigint_keeps_the_finished_chunks_and_resume_completes(clusters, tmp_path) -> None:
    args = ["--states", str(SIGINT_STATES), "--chunk-size", "10", "--scheduler", clusters[2], "--quiet",
            "--json", str(tmp_path / "int.json")]
    results = tmp_path / "int.results.jsonl"
    child = subprocess.Popen([sys.executable, "-m", "homotopy_guidance.envelope", *args],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + SIGINT_WAIT
    while time.monotonic() < deadline and child.poll() is None:
        if results.exists() and len(results.read_text().splitlines()) >= 3:
            break
        time.sleep(0.005)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert child.returncode == EXIT_INTERRUPTED, err
    kept = _records(results)
    assert 20 <= len(kept) < SIGINT_STATES, "the sweep finished before the SIGINT: make it longer"
    assert "interrupted" in err and "Traceback" not in err
    assert envelope.main([*args, "--resume"]) in (0, EXIT_FALSE_OK)
    done = _records(results)
    assert [r["id"] for r in done] == list(range(SIGINT_STATES))
    assert [r for r in done if r["id"] in {k["id"] for k in kept}] == kept
    spot = list(range(0, SIGINT_STATES, 97))
    assert [done[i] for i in spot] == comparable(run_chunk(SweepSpec(states=SIGINT_STATES), spot))


# ------------------------------------------------------------------------------ sampling
def test_a_state_depends_on_the_seed_and_its_id_only() -> None:
    small, large = SweepSpec(seed=3, states=10), SweepSpec(seed=3, states=10_000)
    assert small.state(7) == large.state(7)
    assert SweepSpec(seed=4).state(7) != small.state(7)
    states = [large.state(i) for i in range(500)]
    for d, (lo, hi) in zip(DIMENSIONS, large.ranges, strict=True):
        values = np.array([s.values[d.name] for s in states]) / d.to_si
        slack = 1e-12 * max(abs(lo), abs(hi))  # rounding of the unit conversion
        assert np.all(values >= lo - slack) and np.all(values <= hi + slack), d.name
    s = states[0]
    assert math.hypot(s.x, s.y) == pytest.approx(s.distance)
    assert abs(s.bank0) <= 0.5 * s.max_bank and s.downrange >= 1.02 * s.distance


# ------------------------------------------------------------------------------ verification
def _corrupt(plan, name: str, index: int, change) -> object:
    values = getattr(plan, name).copy()
    values[index] = change(values[index])
    return replace(plan, **{name: values})


def test_the_tools_verification_rejects_corrupted_plans() -> None:
    state = envelope_state(5000.0, 2.0, bearing_deg=150.0, heading_deg=30.0)
    plan, record = plan_state(state)
    assert plan.ok and record["verified"] is True and record["failures"] == []
    top = int(np.argmax(np.abs(plan.bank_angle)))
    corruptions = {
        "starts": _corrupt(plan, "x", 0, lambda v: v + 30.0),
        "ends": _corrupt(plan, "y", -1, lambda v: v + 30.0),
        "banks": _corrupt(plan, "bank_angle", top, lambda v: math.copysign(math.radians(33.0), v)),
        "arc length ends at": replace(plan, arc_length=plan.arc_length * 1.02),
    }
    for expected, bad in corruptions.items():
        record = outcome(state, bad)
        assert record["status"] == "OK" and record["verified"] is False, expected
        assert envelope.is_false_ok(record) and not envelope.verified_ok(record)
        assert any(f.startswith(expected) for f in record["failures"]), (expected, record["failures"])
    longer = replace(state, values={**state.values, "downrange_ratio": 2.1})
    assert any("polyline length" in f for f in outcome(longer, plan)["failures"])


def test_in_a_wind_the_air_path_is_verified_to_the_moving_target_and_the_ground_path_to_the_threshold() -> None:
    state = envelope_state(5000.0, 2.0, bearing_deg=150.0, heading_deg=30.0, wind=(15.0, 60.0))
    plan, record = plan_state(state)
    assert plan.ok and record["verified"] is True and record["failures"] == []
    assert plan.wind == pytest.approx((state.wind.east, state.wind.north))
    bound = envelope.bound_named("dubins").label(state)
    assert record["shortest"] == pytest.approx(bound.shortest, abs=1e-6)  # the planner's D is the tool's
    corruptions = {
        "ground path is": replace(plan, x=plan.x + 5.0),  # not the air path drifted by the wind
        "ground track at the threshold": _corrupt(plan, "heading", -1, lambda v: v + math.radians(1.0)),
        "ends": _corrupt(plan, "air_y", -1, lambda v: v + 30.0),  # the air path misses the moving target
        "starts": replace(plan, air_heading=plan.heading),  # the ground track is not the air heading
    }
    for expected, bad in corruptions.items():
        failures = outcome(state, bad)["failures"]
        assert any(f.startswith(expected) for f in failures), (expected, failures)
    calm = replace(state, values={**state.values, "wind_speed": 0.0})
    assert outcome(calm, plan)["verified"] is False  # a windy plan is not the still-air plan


def test_a_state_recorded_before_the_wind_dimensions_is_in_still_air() -> None:
    recorded = envelope_state(5000.0, 2.0, bearing_deg=150.0, heading_deg=30.0)
    values = {k: v for k, v in recorded.values.items() if not k.startswith("wind")}
    state = EnvelopeState.from_json({"id": 3, **values})
    assert state.wind == envelope.Wind() and state.values["wind_speed"] == 0.0


# ------------------------------------------------------------------------------ feasibility bounds
def test_the_dubins_bound_labels_known_states() -> None:
    bound = envelope.bound_named("dubins")
    straight_in = bound.label(envelope_state(5000.0, 2.0))
    assert straight_in.label is Label.FEASIBLE and straight_in.shortest == pytest.approx(5000.0)
    # V 50 m/s: required = max(1.15 D, D + 4 V max_bank / max_roll_rate) = max(5750, 5300)
    assert straight_in.required == pytest.approx(5750.0)
    assert bound.label(envelope_state(5000.0, 1.1)).label is Label.MARGINAL
    assert bound.label(envelope_state(5000.0, 0.95)).label is Label.INFEASIBLE
    away = bound.label(envelope_state(5000.0, 1.1, heading_deg=180.0))  # flying away: a 180 deg turn first
    assert away.label is Label.INFEASIBLE and away.shortest > 5500.0
    # close in, the roll-ins dominate: D + 4 V max_bank / max_roll_rate + V |bank0| / max_roll_rate
    banked = bound.label(envelope_state(1000.0, 1.5, bank_fraction=0.5, airspeed=80.0))
    assert banked.required == pytest.approx(1000.0 + 80.0 * (4.0 * 1.5 + 0.75))
    assert banked.label is Label.MARGINAL


def test_the_dubins_bound_in_a_headwind_is_to_the_moving_target() -> None:
    bound = envelope.bound_named("dubins")
    # straight in 5 km at V 50 m/s into a 10 m/s headwind: the air path of L m ends where the air mass has
    # the threshold after L / V s, 10 L / 50 m beyond it: D = 5000 + 0.2 L
    for ratio, label in ((1.2, Label.INFEASIBLE), (1.4, Label.MARGINAL), (1.8, Label.FEASIBLE)):
        state = envelope_state(5000.0, ratio, wind=(10.0, 180.0))
        result = bound.label(state)
        assert result.shortest == pytest.approx(5000.0 + 0.2 * state.downrange)
        assert result.label is label, ratio
    gale = bound.label(envelope_state(5000.0, 3.0, wind=(50.0, 90.0)))  # beyond the airspeed: no track holds
    assert gale.label is Label.INFEASIBLE and gale.shortest == math.inf
    plan, record = plan_state(envelope_state(5000.0, 3.0, wind=(50.0, 90.0)))
    assert record["status"] == "INFEASIBLE" and "at or above the airspeed" in record["message"]
    tail = bound.label(envelope_state(5000.0, 1.0, wind=(10.0, 0.0)))
    assert tail.shortest == pytest.approx(4000.0) and tail.label is Label.FEASIBLE  # 5000 >= 1.15 D = 4600


@dataclass(frozen=True)
class StraightLineBound:
    """A toy: D = the straight-line distance, feasible from 1.5 D."""

    name: str = "straight-line-toy"
    description: str = "D = distance; feasible from 1.5 D"

    def label(self, state: EnvelopeState) -> BoundResult:
        return BoundResult(label_for(state.downrange, state.distance, 1.5 * state.distance), state.distance,
                           1.5 * state.distance)


def test_a_bound_plugged_in_by_name_relabels_the_sweep(reference, tmp_path) -> None:
    ref_dir, ref = reference
    envelope.register_bound(StraightLineBound())
    try:
        results = tmp_path / "toy.results.jsonl"
        results.write_text((ref_dir / "ref.results.jsonl").read_text())  # relabel: nothing planned
        assert envelope.main(_args(tmp_path, "toy", "--resume", "--bound", "straight-line-toy")) in (0, EXIT_FALSE_OK)
    finally:
        envelope.BOUNDS.pop("straight-line-toy")
    toy = _summary(tmp_path, "toy")
    assert toy["bound"]["name"] == "straight-line-toy" and toy["run"]["throughput"]["plans"] == 0
    assert toy["labels"] != ref["labels"] and toy["labels"]["infeasible"] == 0  # every ratio is >= 1.02
    assert toy["false_ok"] == ref["false_ok"]


def test_statuses_group_by_the_planners_message_pattern() -> None:
    from homotopy_guidance.envelope_report import cause, wilson

    two_turns = "turn -1: needs 54.2 deg bank > limit 30.0; turn +1: needs 41.0 deg bank > limit 30.0"
    assert cause(two_turns) == "needs # deg bank > limit #"
    listed = ("no verified path within the limits (turn +1 (homotopy): needs 38.4 deg bank > limit 30.0; "
              "turn -1 (limits inside): residual above tolerance (alpha = 0.75))")
    assert cause(listed) == ("no verified path within the limits: homotopy: needs # deg bank > limit # | "
                             "limits inside: residual above tolerance (alpha = #)")
    below = "shortest flyable path D = 7390 m > downrange 4609 m"
    assert cause(below) == "shortest flyable path D = # m > downrange # m"
    lo, hi = wilson(95, 100)
    assert lo == pytest.approx(0.8882, abs=1e-4) and hi == pytest.approx(0.9785, abs=1e-4)
    assert wilson(0, 50)[0] == 0.0 and math.isnan(wilson(0, 0)[0])


# ------------------------------------------------------------------------------ replay and errors
def test_replay_prints_the_solvers_record_and_plots_the_alpha_path(tmp_path, capsys) -> None:
    plot = tmp_path / "alpha.png"
    assert envelope.main(["--replay-state", "3", "--seed", "1", "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("state 3:") and "bound dubins" in out and "plan: " in out
    assert "branch right" in out and "branch left" in out and " 1.000 " in out
    assert plot.stat().st_size > 10_000
    state_file = tmp_path / "state.json"
    state_file.write_text(json.dumps(SweepSpec().state(3).to_json()))
    assert envelope.main(["--replay-json", str(state_file)]) == 0
    assert capsys.readouterr().out.splitlines()[:4] == out.splitlines()[:4]


@pytest.mark.parametrize("argv", [
    ["--distance", "5000", "1000"],
    ["--max-bank", "85"],
    ["--airspeed", "30", "40", "50"],
    ["--bound", "no-such-bound"],
    ["--scaling", "--scheduler", "tcp://127.0.0.1:1"],
    ["--states", "0"],
    ["--no-such-option"],
    ["--plot", "x.png"],
])
def test_usage_errors_are_one_line_and_exit_2(argv, tmp_path, capsys) -> None:
    assert envelope.main([*argv, "--json", str(tmp_path / "u.json")]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith(f"{envelope.PROG}: error: "), err


def test_resume_refuses_a_results_file_of_other_options(clusters, reference, tmp_path, capsys) -> None:
    ref_dir, _ = reference
    (tmp_path / "other.results.jsonl").write_text((ref_dir / "ref.results.jsonl").read_text())
    assert envelope.main(_args(tmp_path, "other", "--resume", "--seed", "2")) == EXIT_USAGE
    assert "other options" in capsys.readouterr().err
    lines = (ref_dir / "ref.results.jsonl").read_text().splitlines()
    header = json.loads(lines[0])
    assert len(header["code"]) == envelope.FINGERPRINT_LENGTH
    # states left to plan, by workers whose code is not the file's: refused (a finished file is only relabelled)
    (tmp_path / "other.results.jsonl").write_text("\n".join([json.dumps({**header, "code": "0" * 16}), lines[1]]))
    assert envelope.main(_args(tmp_path, "other", "--resume", "--scheduler", clusters[2])) == EXIT_USAGE
    assert "other planning code" in capsys.readouterr().err


def test_the_module_runs_without_dask_imported() -> None:
    code = "import sys, homotopy_guidance.envelope; print('distributed' in sys.modules)"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=dict(os.environ))
    assert run.stdout.strip() == "False", run.stderr
