# Newcomer entry points; each runs tools/setup.sh first (apt, .venv, catkin build; idempotent).
.PHONY: setup test unit rostest demo bench lint format worlds clean fuzz

setup:
	@bash tools/setup.sh

test: setup
	@bash tools/run_tests.sh all

unit: setup
	@bash tools/run_tests.sh unit

rostest: setup
	@bash tools/run_tests.sh rostest

demo: setup
	@bash tools/demo.sh

# the front-door fuzzer (test/unit/fuzz_front_door.py) from random seeds, 20,000 examples, in 1 GiB
fuzz: setup
	@bash -c 'source env.sh && ulimit -v 1048576 && HYPOTHESIS_PROFILE=fuzz python -m pytest test/unit/fuzz_front_door.py -q -p no:cacheprovider --hypothesis-show-statistics'

bench: setup
	@bash -c 'source env.sh && rosrun pr2_assembly bench all'

lint: setup
	@.venv/bin/ruff check src scripts test bench && .venv/bin/ruff format --check src scripts test bench

format: setup
	@.venv/bin/ruff format src scripts test bench

worlds: setup
	@bash -c 'source env.sh && python -m pr2_assembly.cli.make_worlds worlds'

clean:
	rm -rf .stamps out .pytest_cache
