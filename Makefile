# The two commands of the README: `make demo` (set up, then run the stand-in robot) and `make test`.
PYTHON ?= python3

.PHONY: setup demo test lint

setup:
	$(PYTHON) -m pip install --quiet --disable-pip-version-check -e '.[dev]'

demo: setup
	dogbo sim --space raibert5d --params default --profile paper5d --seconds 30
	dogbo landscape --space raibert5d --n 64 --seconds 5

test: setup
	$(PYTHON) -m ruff check backend sim_workers tests benchmarks
	$(PYTHON) -m pytest -q

lint:
	$(PYTHON) -m ruff check backend sim_workers tests benchmarks
