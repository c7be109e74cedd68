"""The energy-aware envelope (``homotopy_guidance_envelope --energy``): heights, glide mode, the energy bound, reserves.

One sweep of a few states at two reserves, on a LocalCluster of 2 worker processes the CLI starts
(module fixture), must have no false OK, every OK plan verified with the glide check, and a reserve
table whose numbers are those of its per-reserve results files. The energy bound must label
hand-made states right (infeasible below D_E, feasible far above, its roll-in and turn terms), the
tool's glide check must reject a plan for another height, and bad energy options are usage errors.
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import pytest
from envelope_helpers import envelope_state

from homotopy_core import STANDARD_GRAVITY as G
from homotopy_guidance import envelope
from homotopy_guidance.envelope import (
    EXIT_FALSE_OK,
    EXIT_USAGE,
    Energy,
    EnvelopeState,
    Label,
    SweepSpec,
    is_false_ok,
    plan_state,
    short_of_energy,
    verified_ok,
    verify_plan,
)
from homotopy_guidance.envelope_report import wilson
from homotopy_guidance.params import default

STATES = 40
RESERVES = (0.0, 30.0)


def _argv(tmp: Path, *extra: str) -> list[str]:
    return ["--energy", "--reserve", *(f"{r:g}" for r in RESERVES), "--states", str(STATES), "--chunk-size", "10",
            "--json", str(tmp / "e.json"), "--quiet", *extra]


@pytest.fixture(scope="module")
def energy_sweep(tmp_path_factory) -> tuple[Path, dict]:
    """The sweep of STATES states at each of RESERVES, on a LocalCluster of 2 workers: (its directory, summary)."""
    tmp = tmp_path_factory.mktemp("energy")
    rc = envelope.main(_argv(tmp, "--workers", "2", "--report", str(tmp / "e.md")))
    summary = json.loads((tmp / "e.json").read_text())
    assert rc == (EXIT_FALSE_OK if any(row["false_ok"] for row in summary["reserves"]) else 0)
    return tmp, summary


def _records(tmp: Path, reserve: float) -> list[dict]:
    """The records of one reserve's results file, by id (its header names the reserve)."""
    lines = (tmp / f"e.results.reserve-{reserve:g}m.jsonl").read_text().splitlines()
    assert json.loads(lines[0])["spec"]["energy"] == {"glide_ratio": default("glide_ratio"), "reserve": reserve}
    return sorted((r for line in lines[1:] for r in json.loads(line)["records"]), key=lambda r: r["id"])


def _labels(records: list[dict]) -> list[Label]:
    bound = envelope.bound_named("energy")
    return [bound.label(EnvelopeState.from_json(r)).label for r in records]


# ------------------------------------------------------------------------------ the sweep on Dask
def test_an_energy_sweep_has_no_false_ok_and_every_ok_plan_passed_the_glide_check(energy_sweep) -> None:
    tmp, summary = energy_sweep
    for reserve in RESERVES:
        records = _records(tmp, reserve)
        assert [r["id"] for r in records] == list(range(STATES))
        assert all(r["energy"]["reserve"] == reserve for r in records)
        assert not any(is_false_ok(r) for r in records)
        ok = [r for r in records if r["status"] == "OK"]
        assert ok and all(r["verified"] is True and r["failures"] == [] for r in ok)
        # the bound is sound: no plan has the energy below D_E
        assert not any(r["status"] == "OK" for r, lab in zip(records, _labels(records), strict=True)
                       if lab is Label.INFEASIBLE)
    report = (tmp / "e.md").read_text()
    assert report.startswith("# Energy-aware envelope sweep") and "## Reserve and coverage" in report
    for name in ("maps", "margin", "reserves"):
        assert (tmp / f"e_{name}.png").stat().st_size > 10_000
    # the default reserve is not swept: the first is detailed
    assert summary["energy"]["reserve"] == RESERVES[0] and summary["bound"]["name"] == "energy"


def test_the_reserve_table_has_a_row_per_reserve_consistent_with_the_records(energy_sweep) -> None:
    tmp, summary = energy_sweep
    rows = summary["reserves"]
    assert [row["reserve"] for row in rows] == list(RESERVES)
    feasible_at = {}
    for row in rows:
        records = _records(tmp, row["reserve"])
        labels = _labels(records)
        assert row["states"] == STATES and row["labels"] == {lab.value: labels.count(lab) for lab in Label}
        feasible = [r for r, lab in zip(records, labels, strict=True) if lab is Label.FEASIBLE]
        covered = sum(verified_ok(r) for r in feasible)
        assert (row["coverage"]["verified_ok"], row["coverage"]["states"]) == (covered, len(feasible))
        assert row["coverage"]["fraction"] == pytest.approx(covered / len(feasible))
        assert row["coverage"]["wilson95"] == pytest.approx(list(wilson(covered, len(feasible))))
        assert row["ok"] == sum(r["status"] == "OK" for r in records)
        assert row["short_of_energy"]["total"] == sum(short_of_energy(r) for r in records) > 0
        assert row["false_ok"] == 0
        assert row["failing_ids"] == [r["id"] for r in feasible if not verified_ok(r)]
        feasible_at[row["reserve"]] = {r["id"] for r in feasible}
    # more reserve, less to spend: a state feasible at the larger reserve is feasible at the smaller
    assert feasible_at[RESERVES[1]] <= feasible_at[RESERVES[0]]


def test_resume_continues_each_reserve_and_refuses_another_reserves_file(energy_sweep, tmp_path, capsys) -> None:
    tmp, summary = energy_sweep
    for reserve in RESERVES:
        name = f"e.results.reserve-{reserve:g}m.jsonl"
        shutil.copy(tmp / name, tmp_path / name)
    assert envelope.main([*_argv(tmp_path), "--resume"]) == 0  # nothing to plan: no cluster
    again = json.loads((tmp_path / "e.json").read_text())
    assert again["run"]["throughput"]["plans"] == 0 and again["reserves"] == summary["reserves"]
    shutil.copy(tmp / "e.results.reserve-0m.jsonl", tmp_path / "one.results.jsonl")
    argv = ["--energy", "--reserve", "10", "--states", str(STATES), "--json", str(tmp_path / "one.json"), "--resume"]
    assert envelope.main(argv) == EXIT_USAGE
    assert "other options" in capsys.readouterr().err


def test_a_failing_or_recorded_state_replays_in_energy_mode(energy_sweep, tmp_path, capsys) -> None:
    tmp, _ = energy_sweep
    record = _records(tmp, RESERVES[1])[3]
    state_file = tmp_path / "state.json"
    state_file.write_text(json.dumps(record))
    assert envelope.main(["--replay-json", str(state_file)]) == 0
    out = capsys.readouterr().out
    assert "bound energy" in out and "reserve 30 m" in out and "glide length available" in out
    assert envelope.main(["--replay-state", "3", "--energy", "--reserve", "30"]) == 0
    assert capsys.readouterr().out.splitlines()[:3] == out.splitlines()[:3]
    spec = SweepSpec(states=STATES, energy=Energy(reserve=30.0))
    command = f"{envelope.PROG} --replay-state 3 --seed 1 --energy --reserve 30"
    assert envelope.replay_command(spec, "energy", 3) == command
    assert SweepSpec.from_json(spec.to_json()) == spec and "energy" not in SweepSpec().to_json()


# ------------------------------------------------------------------------------ the energy bound, by hand
def _state(distance: float, ratio: float, reserve: float = 20.0, **kwargs) -> EnvelopeState:
    """A gliding state of the default glide ratio with ``reserve`` (:func:`envelope_helpers.envelope_state`)."""
    return envelope_state(distance, ratio, energy=Energy(default("glide_ratio"), reserve), **kwargs)


def test_a_state_has_the_height_whose_glide_is_its_downrange() -> None:
    s = _state(5000.0, 2.0)
    assert s.z == pytest.approx(15.0 + 2.0 * 5000.0 / 9.0)
    assert s.height_to_spend == pytest.approx(s.z - 15.0 - 20.0)
    assert s.downrange == pytest.approx(2.0 * 5000.0 - 9.0 * 20.0)  # L: the reserve is not spent
    assert s.sample().z == s.z and replace(s, energy=None).sample().z == 0.0


def test_the_energy_bound_labels_hand_made_states() -> None:
    bound = envelope.bound_named("energy")
    # straight in: D_E = the distance (the 500 m final, then 4500 m to it on the centreline), no turn
    straight = bound.label(_state(5000.0, 2.0))
    assert straight.label is Label.FEASIBLE and straight.shortest == pytest.approx(5000.0)
    # required = max(1.15 D_E, D_E + 4 V b_p / p) with b_p = 30 - 5 deg: max(5750, 5250)
    assert straight.required == pytest.approx(5750.0)
    assert bound.label(_state(5000.0, 1.1)).label is Label.MARGINAL  # L = 5500 - 180 m
    assert bound.label(_state(5000.0, 1.02)).label is Label.INFEASIBLE  # L = 5100 - 180 m < D_E
    assert bound.label(_state(5000.0, 1.1, reserve=0.0)).label is Label.MARGINAL
    # close in, the roll-ins at the planning bank dominate: D_E + V (4 b_p + |bank0|) / p, bank0 = 15 deg
    banked = bound.label(_state(1000.0, 1.6, airspeed=80.0, bank_fraction=0.5))
    assert banked.shortest == pytest.approx(1000.0) and banked.required == pytest.approx(1000.0 + 80.0 * (5.0 + 0.75))
    # flying away: a half turn at least, whose cost by the glide model is added
    away = bound.label(_state(5000.0, 3.0, heading_deg=180.0))
    v, planning = 50.0, math.radians(25.0)
    rolls = 4.0 * v * planning / math.radians(20.0)
    half_turn = default("induced_share") * v**2 / G * math.tan(planning) * math.pi
    assert away.shortest > 5000.0 + math.pi * v**2 / (G * math.tan(planning))
    assert away.required >= max(1.15 * away.shortest, away.shortest + rolls) + half_turn
    # feasible by the lengths, but below final.min_height (60 m): the node makes no new plan there by design
    low = _state(300.0, 1.3, reserve=0.0, airspeed=10.0)
    assert low.z < default("final_min_height") and low.downrange >= bound.label(low).required
    assert bound.label(low).label is Label.MARGINAL
    assert plan_state(low)[0].status.name == "INFEASIBLE"
    with pytest.raises(ValueError, match="--energy"):
        bound.label(replace(low, energy=None))


def test_ok_plans_pass_the_tools_glide_check_and_fail_it_for_another_height() -> None:
    state = _state(4000.0, 2.5, heading_deg=90.0)
    plan, record = plan_state(state)
    assert plan.ok and record["verified"] is True and record["failures"] == []
    assert plan.height_to_spend == pytest.approx(state.height_to_spend)
    assert plan.height_margin == pytest.approx(20.0, abs=1.0)  # it arrives with the reserve
    assert plan.shortest == envelope.bound_named("energy").label(state).shortest  # the planner's own D_E
    other = replace(state, energy=Energy(default("glide_ratio"), 30.0))
    failures = verify_plan(plan, other).failures
    assert any(f.startswith("costs ") and "of height by the glide model" in f for f in failures), failures
    short = plan_state(_state(4000.0, 1.02))[1]
    assert short_of_energy(short) and short["verified"] is None


# ------------------------------------------------------------------------------ usage errors
@pytest.mark.parametrize(("argv", "says"), [
    (["--energy", "--reserve", "-5"], "--reserve -5: needs 0 <= value <= 1000"),
    (["--energy", "--reserve", "10", "10"], "must differ"),
    (["--reserve", "10"], "go with --energy"),
    (["--energy", "--glide-ratio", "0"], "--glide-ratio 0"),
    (["--bound", "energy"], "--energy sweep"),
    (["--energy", "--scaling"], "no --energy"),
    (["--energy", "--max-bank", "4"], "--max-bank must be above 5 deg"),
    (["--energy", "--reserve", "0", "10", "--replay-state", "1"], "one --reserve"),
])
def test_energy_usage_errors_are_one_line_and_exit_2(argv, says, tmp_path, capsys) -> None:
    assert envelope.main([*argv, "--json", str(tmp_path / "u.json")]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith(f"{envelope.PROG}: error: "), err
    assert says in err, err
