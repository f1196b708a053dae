# The two commands of the README: `make serve` (set up, then start the service with its demo study)
# and `make test` (set up, then lint and run every test).
PYTHON ?= python3

.PHONY: setup serve demo-sim test lint

setup:
	$(PYTHON) -m pip install --quiet --disable-pip-version-check -e '.[dev]'

serve: setup
	dogbo serve

demo-sim: setup
	dogbo sim --space raibert5d --params default --profile paper5d --seconds 30

test: setup
	$(PYTHON) -m ruff check backend sim_workers tests benchmarks
	$(PYTHON) -m pytest -q

lint:
	$(PYTHON) -m ruff check backend sim_workers tests benchmarks
