# The two commands of the README: `make serve` (set up, then start the service with its demo study)
# and `make test` (set up, then lint and run every test).
PYTHON ?= python3
CHROMIUM ?= /usr/bin/chromium

.PHONY: setup frontend browser serve demo-sim test lint

setup: frontend
	$(PYTHON) -m pip install --quiet --disable-pip-version-check -e '.[dev]'

# The web UI: TypeScript built by Vite into frontend/dist, which the server serves at /.
frontend:
	cd frontend && npm ci --no-audit --no-fund --silent && npm run --silent build

# The browser tests drive Debian's Chromium (Playwright cannot download its own browser here).
browser:
	@test -x $(CHROMIUM) || (apt-get update -qq && apt-get install -y -qq chromium)

serve: setup
	dogbo serve

demo-sim: setup
	dogbo sim --space raibert5d --params default --profile paper5d --seconds 30

test: setup browser
	$(PYTHON) -m ruff check backend sim_workers tests benchmarks
	cd frontend && npm run --silent typecheck
	cd frontend && npm run --silent test
	$(PYTHON) -m pytest -q

lint:
	$(PYTHON) -m ruff check backend sim_workers tests benchmarks
	cd frontend && npm run --silent typecheck
