# Two commands do everything on a fresh machine: `make demo` and `make test`.
SHELL := /bin/bash
RUN := source ./env.sh &&

.PHONY: setup demo test test-realtime test-unit test-system test-durations lint bench profile tune link clean

setup:
	@bash scripts/setup.sh

demo: setup
	@$(RUN) python launch_scripts/run_paper_cases.py --out runs/paper
	@$(RUN) python launch_scripts/study.py ros2_ws/src/sc_study/config/load_force.yaml --out runs/study/load_force

# make test: every test but the real-time ones, on TEST_WORKERS pytest workers (pytest-xdist; a test file
# stays on one worker, so the runs a file shares are made once). docs/testing.md says where the time goes.
TEST_WORKERS ?= 2
PYTEST := python -m pytest -q -p no:cacheprovider
PARALLEL := -n $(TEST_WORKERS) --dist loadfile

test: setup lint
	@$(RUN) $(PYTEST) $(PARALLEL) --durations=15 -m "not realtime_timing" ros2_ws/src tests

# make test with every test's duration, summed per file (docs/testing.md's table): runs/tests/durations.txt.
test-durations: setup
	@mkdir -p runs/tests
	@set -o pipefail; $(RUN) $(PYTEST) $(PARALLEL) --durations=0 -m "not realtime_timing" ros2_ws/src tests | tee runs/tests/durations.txt
	@python3 scripts/test_durations.py runs/tests/durations.txt

test-realtime: setup
	@$(RUN) $(PYTEST) -m realtime_timing tests

test-unit: setup
	@$(RUN) $(PYTEST) -m "not realtime_timing" ros2_ws/src

test-system: setup
	@$(RUN) $(PYTEST) $(PARALLEL) -m "not realtime_timing" tests

bench: setup
	@$(RUN) python scripts/bench.py

# The shipped tuning problems (each tunes the three laws) and the laws side by side (README, "Which law, which gains").
tune: setup
	@$(RUN) python launch_scripts/study.py --tune ros2_ws/src/sc_study/config/tune_step.yaml --out runs/tune/step
	@$(RUN) python launch_scripts/study.py --tune ros2_ws/src/sc_study/config/tune_reciprocation.yaml --out runs/tune/reciprocation
	@$(RUN) python scripts/compare_laws.py --step-tuned runs/tune/step --tracking-tuned runs/tune/reciprocation

# The controller's link: the shipped latency and loss studies and the delay margins (README, "What the network does").
link: setup
	@$(RUN) python scripts/link_study.py --out runs/link

profile: setup
	@$(RUN) python scripts/profile_run.py -- --deployment composed

lint: setup
	@.venv/bin/ruff check .

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .venv/.stamps/build
