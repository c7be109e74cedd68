"""Benchmark entry point: homotopy_core vs CasADi + IPOPT vs scipy solve_bvp (issue 6).

Usage::

    python bench/run.py [--quick] [--out docs/benchmarks.md] [--json FILE]

Writes the markdown report (tables), a PNG next to it and prints the tables. ``--quick``
runs fewer repeats and cases (the smoke test uses it); its numbers are not the benchmark.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from cases import envelope_cases, seed_cases
from constrained import run_constrained
from constrained_report import plot as plot_constrained
from harness import run_cases
from machine import baseline_loop, load_text, machine_info, noise_profile
from plot import plot
from profiling import breakdown, cprofile_top, kernel_parts
from report import Report
from report_markdown import markdown, node_section
from scaling import reference, run_scaling
from solvers import Bvp, Homotopy, Ipopt
from summary_json import write_json

import homotopy_core


@dataclass(frozen=True)
class Config:
    """Repeats and sizes of one benchmark run."""

    seed_repeats: dict[str, int]
    envelope_repeats: dict[str, int]
    envelope_count: int
    seed_case_count: int
    scaling_nodes: list[int]
    scaling_repeats: tuple[int, int]
    profile_solves: int
    node_seconds: float
    """Recording time per node configuration; 0 skips the node."""
    reference_tol: float
    noise_seconds: float
    """Calls per length of the machine's noise profile, in seconds."""
    constrained_states: int
    """States of the constrained-planning part (issue 14)."""
    constrained_compared: int
    """Of its OK plans, those solved by IPOPT from every start as well."""


FULL = Config(
    seed_repeats={"homotopy": 300, "ipopt": 100, "solve_bvp": 10},
    envelope_repeats={"homotopy": 10, "ipopt": 3, "solve_bvp": 1},
    envelope_count=200,
    seed_case_count=5,
    scaling_nodes=[25, 50, 100, 200, 400],
    scaling_repeats=(50, 20),
    profile_solves=300,
    node_seconds=20.0,
    reference_tol=1e-10,
    noise_seconds=1.0,
    constrained_states=2000,
    constrained_compared=100,
)
QUICK = Config(
    seed_repeats={"homotopy": 5, "ipopt": 3, "solve_bvp": 1},
    envelope_repeats={"homotopy": 2, "ipopt": 1, "solve_bvp": 1},
    envelope_count=2,
    seed_case_count=3,
    scaling_nodes=[25, 50, 100],
    scaling_repeats=(3, 2),
    profile_solves=10,
    node_seconds=0.0,
    reference_tol=1e-8,
    noise_seconds=0.05,
    constrained_states=60,
    constrained_compared=4,
)


def warm_up_times() -> dict[str, float]:
    """First-call costs, reported apart from the timed repeats."""
    case = seed_cases()[0]
    out = {}
    t0 = time.perf_counter()
    Homotopy().solve(case)
    out["homotopy first solve in process (numba cache load or JIT compile)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    homotopy_core.warm_up()
    out["homotopy_core.warm_up() after it"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ipopt = Ipopt()
    out["IPOPT nlpsol build, N = 100 (once per N)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ipopt.solve(case)
    out["IPOPT first solve"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    Bvp().solve(case)
    out["solve_bvp first solve"] = time.perf_counter() - t0
    return out


def node_latency(seconds: float) -> str:
    """Run bench/node_latency.py in a child process (rclpy stays out of this one); markdown or why not."""
    if shutil.which("homotopy_guidance_node") is None:
        return (
            "Not measured: `homotopy_guidance_node` is not on PATH (`source ros2_ws/activate` after `make setup` "
            "puts it there), so there was no node to spawn. Nothing here is estimated."
        )
    out = Path("build/bench/node_latency.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    script = Path(__file__).with_name("node_latency.py")
    print("node latency ...", flush=True)
    proc = subprocess.run(
        [sys.executable, str(script), "--seconds", str(seconds), "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    if proc.returncode != 0:
        return f"node_latency.py FAILED (exit {proc.returncode}); nothing measured:\n\n```\n{proc.stderr[-2000:]}\n```"
    return node_section(json.loads(out.read_text()))


def run(config: Config, command: str) -> Report:
    """Every part of the benchmark, in order, in this process."""
    load_start = load_text()
    print("warm-up ...", flush=True)
    warm = warm_up_times()
    solvers = {"homotopy": Homotopy(), "ipopt": Ipopt(), "solve_bvp": Bvp()}
    fig1 = seed_cases()[0]
    baselines = {"homotopy": baseline_loop(lambda: solvers["homotopy"].solve(fig1))}
    print("seed cases ...", flush=True)
    seed = run_cases(seed_cases()[: config.seed_case_count], solvers, config.seed_repeats, baselines=baselines)
    print("the machine's own spread ...", flush=True)
    noise = noise_profile(seconds_each=config.noise_seconds)
    print(f"envelope ({config.envelope_count} cases) ...", flush=True)
    env = run_cases(envelope_cases(config.envelope_count), solvers, config.envelope_repeats)
    print("scaling ...", flush=True)
    scal = run_scaling(fig1, config.scaling_nodes, *config.scaling_repeats)
    ref = reference(fig1, config.reference_tol)
    print("profile ...", flush=True)
    prof = breakdown(fig1, rounds=config.profile_solves)
    top, total = cprofile_top(fig1, solves=config.profile_solves)
    kernel = kernel_parts(fig1, calls=20 * config.profile_solves)
    node = node_latency(config.node_seconds) if config.node_seconds else "Not run (--quick)."
    print(f"constrained planning ({config.constrained_states} states) ...", flush=True)
    constrained = run_constrained(config.constrained_states, config.constrained_compared)
    machine = machine_info()
    machine["load average (1, 5, 15 min) at start"] = load_start
    machine["load average at end"] = load_text()
    return Report(command, machine, warm, seed, env, scal, ref, prof, top, total, node, kernel, noise, constrained)


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, run, write the outputs."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few repeats and cases (smoke test)")
    parser.add_argument("--out", type=Path, default=Path("docs/benchmarks.md"), help="markdown report")
    parser.add_argument(
        "--json", type=Path, default=Path("build/bench/benchmarks.json"), help="JSON of every run (not committed)"
    )
    args = parser.parse_args(argv)
    blas = os.environ.get("OPENBLAS_NUM_THREADS")
    command = "python bench/run.py " + " ".join(argv if argv is not None else sys.argv[1:])
    command = command if blas is None else f"OPENBLAS_NUM_THREADS={blas} {command}"
    if blas != "1":
        print(
            "warning: OPENBLAS_NUM_THREADS is not 1 (make bench sets it): BLAS worker threads left spinning by "
            "solve_bvp can share the machine with the next solver's calls and lump into its CPU times",
            file=sys.stderr,
        )
    report = run(QUICK if args.quick else FULL, command.strip())
    text = write_outputs(report, args.out)
    print(text)
    if args.json:  # always set (a default), kept for an explicit empty value
        write_json(report, args.json)
    return 0


def write_outputs(report: Report, out: Path) -> str:
    """Write the markdown report and its PNG next to it; return the markdown text."""
    out.parent.mkdir(parents=True, exist_ok=True)
    png = out.with_suffix(".png")
    plot(report, png)
    constrained_png = out.with_name(f"{out.stem}_constrained.png")
    if report.constrained is not None:
        plot_constrained(report.constrained, constrained_png)
    text = markdown(report, png.name, constrained_png.name)
    out.write_text(text)
    return text


if __name__ == "__main__":
    sys.exit(main())
