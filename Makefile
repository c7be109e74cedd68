# Two commands for a newcomer: `make demo` and `make test` (each sets up first if needed).
# setup  build .venv (ROS 2 Jazzy from PyPI wheels, pinned) and colcon-build ros2_ws
# demo   the main job on the bundled default scenario (prints the plan, writes a plot)
# test   every test under tests/ (fails if none ran)
# lint   ruff over the project's Python code
# clean  remove everything setup and demo made
SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c
.DEFAULT_GOAL := demo
.PHONY: setup demo test lint clean bench soak FORCE

PYTHON ?= python3
ACTIVATE := source ros2_ws/activate
PY_VERSION := $(shell $(if $(wildcard .venv/bin/python),.venv/bin/python,$(PYTHON)) -c 'import sys; print("%d%d" % sys.version_info[:2])')

# setup re-runs when any of these change (or ros2_ws/install is gone); otherwise the
# stamp makes it a no-op. Python modules of homotopy_core and homotopy_guidance are not
# inputs: both are installed as links to the source (editable / --symlink-install).
SETUP_INPUTS := ros2_ws/bootstrap.sh ros2_ws/fix_cmake_exports.py ros2_ws/lock.py \
	ros2_ws/requirements.txt $(wildcard ros2_ws/constraints-py$(PY_VERSION).txt) \
	homotopy_core/pyproject.toml $(shell find msg_defs -type f) \
	$(shell find homotopy_guidance -type f -not -path 'homotopy_guidance/homotopy_guidance/*')
STAMP := .venv/.setup-stamp

setup: $(STAMP)

$(STAMP): $(SETUP_INPUTS) $(if $(wildcard ros2_ws/install/local_setup.bash),,FORCE)
	PYTHON=$(PYTHON) ros2_ws/bootstrap.sh
	touch $@

# The guidance node (its own process, real DDS) on a scripted engine-out state 4 km abeam
# the threshold heading downwind: prints the plan and writes build/demo/approach.png.
# Then a bundled recorded flight (tests/fixtures/bags/downwind_right, seed Fig. 3, made by
# homotopy_guidance_sim) replayed through the live node on sim time: prints the replay
# summary, records the node's outputs (build/demo/replay_downwind_right, mcap) and draws
# build/demo/replay_downwind_right.png (track, plans over the runway, bank command).
DEMO_FLIGHT := downwind_right
demo: setup
	mkdir -p build/demo
	$(ACTIVATE) && homotopy_guidance_demo --out build/demo
	rm -rf build/demo/replay_$(DEMO_FLIGHT)
	$(ACTIVATE) && homotopy_guidance_replay tests/fixtures/bags/$(DEMO_FLIGHT) --rate 0 \
		--params homotopy_guidance/homotopy_guidance/scenarios/$(DEMO_FLIGHT).yaml \
		--out build/demo/replay_$(DEMO_FLIGHT) --report build/demo/replay_$(DEMO_FLIGHT).png
	@echo "report: build/demo/replay_$(DEMO_FLIGHT).png"

# pytest exit 5 = no tests collected: a failure here, CI must not pass having run nothing.
test: setup
	$(ACTIVATE); rc=0; python -m pytest tests -p no:cacheprovider || rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: FAILED: pytest collected no tests" >&2; fi; \
	exit $$rc

lint: setup
	$(ACTIVATE) && ruff check homotopy_core homotopy_guidance tests bench ros2_ws

# Benchmarks (issue 6): homotopy_core vs CasADi + IPOPT vs scipy solve_bvp, written to
# docs/benchmarks.md and docs/benchmarks.png (tables also printed). casadi is homotopy_core's
# `bench` extra, which setup installs from the lock; if it is missing anyway (a venv set up
# before the extra existed), it is installed here at the locked version. One BLAS thread:
# numpy's OpenBLAS workers otherwise spin on the second core after a large solve_bvp call,
# during the next solver's calls (the approach solve itself calls no BLAS).
bench: setup
	$(ACTIVATE); lock=ros2_ws/constraints-py$(PY_VERSION).txt; \
	if ! python -c 'import casadi' 2>/dev/null; then \
		pip install -q --disable-pip-version-check -c "$$lock" casadi; \
	fi; \
	OPENBLAS_NUM_THREADS=1 python bench/run.py --out docs/benchmarks.md

# Soak (issue 7): 100,000 aircraft_state messages at the highest rate the node sustains (a ramp
# finds it), RSS and missed bank_command periods; writes docs/soak.md. Several minutes.
soak: setup
	mkdir -p build
	$(ACTIVATE) && python -m homotopy_guidance.soak --out docs/soak.md

# JSBSim: every bundled scenario flown engine out on the c172p and the c182 (homotopy_guidance_sim
# --model jsbsim:NAME, lock-step with the node), a wind and a sensor-noise flight; writes
# docs/jsbsim.md (one table, the autopilot's gains and roll steps) and docs/jsbsim/*.png. ~3 min.
.PHONY: jsbsim jsbsim-mc jsbsim-gusts gusts-point-mass
jsbsim: setup
	$(ACTIVATE) && python -m homotopy_guidance.jsbsim_report --out docs/jsbsim.md

# JSBSim Monte Carlo: 50 seeded engine-out glides over the envelope (docs/jsbsim_mc.md; ~15 min).
jsbsim-mc: setup
	$(ACTIVATE) && python -m homotopy_guidance.jsbsim_mc --flights 50 --seed 1 --out docs/jsbsim_mc.md

# Gusts (the wind issue's bar): 20 of those glides in Dryden gusts of 3 m/s rms, flight K with gust seed K + 1,
# both JSBSim models (docs/jsbsim_gusts.md + docs/jsbsim/gusts.png; ~8 min), or the point mass
# (docs/gusts_point_mass.md + docs/jsbsim/gusts_point_mass.png; ~1 min).
jsbsim-gusts: setup
	$(ACTIVATE) && python -m homotopy_guidance.jsbsim_mc --flights 20 --seed 1 --gusts 3 --out docs/jsbsim_gusts.md

gusts-point-mass: setup
	$(ACTIVATE) && python -m homotopy_guidance.jsbsim_mc --flights 20 --seed 1 --gusts 3 --models point_mass \
		--out docs/gusts_point_mass.md

# Envelope: the certification sweep (homotopy_guidance_envelope, docs/envelope.md) on a Dask LocalCluster of
# both cores: every sampled state planned by the node's planner, every OK plan verified, coverage and false OKs,
# maps docs/envelope_*.png, summary docs/envelope.json, the 1 -> 2 worker scaling timed in the same run
# (--scaling). Per-chunk results for --resume in build/envelope/. Exit code 1 if an OK plan fails the check.
# envelope-large: 1e5 states; prints the throughput (plans/s per worker core), report docs/envelope_large.md.
# envelope-energy: the energy-aware envelope (issue 17, --energy): each state given the height whose glide is its
# downrange, planned in glide mode with the node's energy defaults, OK plans verified with the glide check, coverage
# by the energy-aware bound; the same 4000 states at reserves 0 10 20 30 m (the trade-off table), report
# docs/envelope_energy.md (+ docs/envelope_energy_*.png), summary build/envelope/energy.json. Exit code 1 on a false OK.
# envelope-wind: the sweep of `make envelope` with every state in its own wind (0-20 m/s, any direction; issue 19),
# labelled by the bound to the moving target; report docs/envelope_wind.md (+ maps). Exit code 1 on a false OK.
.PHONY: envelope envelope-large envelope-energy envelope-wind
envelope: setup
	mkdir -p build/envelope
	$(ACTIVATE) && OPENBLAS_NUM_THREADS=1 homotopy_guidance_envelope --workers 2 --scaling \
		--report docs/envelope.md --json docs/envelope.json --results build/envelope/envelope.results.jsonl

envelope-large: setup
	mkdir -p build/envelope
	$(ACTIVATE) && OPENBLAS_NUM_THREADS=1 homotopy_guidance_envelope --states 100000 --workers 2 \
		--report docs/envelope_large.md --json build/envelope/large.json

envelope-energy: setup
	mkdir -p build/envelope
	$(ACTIVATE) && OPENBLAS_NUM_THREADS=1 homotopy_guidance_envelope --energy --reserve 0 10 20 30 --workers 2 \
		--report docs/envelope_energy.md --json build/envelope/energy.json

envelope-wind: setup
	mkdir -p build/envelope
	$(ACTIVATE) && OPENBLAS_NUM_THREADS=1 homotopy_guidance_envelope --wind-speed 0 20 --workers 2 \
		--report docs/envelope_wind.md --json build/envelope/wind.json

clean:
	rm -rf .venv ros2_ws/build ros2_ws/install ros2_ws/log build .pytest_cache .ruff_cache .hypothesis

FORCE:
