# The project's two commands: `make demo` (the main job) and `make test` (the whole suite).
# Both build the environment first (env/setup.sh: idempotent, seconds when up to date).
SHELL := /bin/bash
RUN := env/run.sh

.PHONY: setup test test-slow lint demo demo-quick reproduce bench clean

setup:
	@bash env/setup.sh

# pytest exits 5 when it collects no test: that is a failure here, not a pass.
test: setup
	@$(RUN) python -m pytest -m 'not slow' $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo 'make test: no tests were collected' >&2; exit 1; fi; exit $$rc

test-slow: setup
	@$(RUN) python -m pytest -m slow $(PYTEST_ARGS)

lint: setup
	@$(RUN) python -m pytest tests/test_lint.py

demo: setup
	@$(RUN) bash scripts/demo.sh

demo-quick: setup
	@$(RUN) bash scripts/demo_quick.sh

# The paper's grid (hours: 44 runs at 3 seeds); ARGS go to lifespan-reproduce, e.g.
# make reproduce ARGS='--only "object_moving_tool1_*" --seeds 1'
reproduce: setup
	@env/ros2-run lifespan_bringup_py lifespan-reproduce $(ARGS)

bench: setup
	@$(RUN) bash scripts/bench/bench.sh

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log .venv
