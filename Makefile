# The two commands of the README: `make serve` (set up, then start the service with its demo study)
# and `make test` (set up, then lint and run every test).
#
# Set-up is done once and again only when what it builds from changes: the Python install when pyproject.toml,
# setup.py or a compiled module (.pyx, or a .py with its .pxd) changes, or when the package no longer imports;
# `npm ci` when package-lock.json changes; the UI's build when its sources change; Chromium when it is missing.
PYTHON ?= python3
CHROMIUM ?= /usr/bin/chromium
STAMPS := .make
PXD := $(wildcard sim_workers/dogbo_sim/*.pxd)
COMPILED := $(wildcard sim_workers/dogbo_sim/*.pyx) $(PXD) $(wildcard $(PXD:.pxd=.py))
UI_SOURCES := $(shell find frontend/src -type f) frontend/index.html frontend/vite.config.ts frontend/tsconfig.json

# An install that no longer imports (another interpreter, a removed site-packages) is redone.
ifneq ($(shell $(PYTHON) -c "import dogbo, dogbo_sim" 2>/dev/null && echo ok),ok)
$(shell rm -f $(STAMPS)/python)
endif

.PHONY: install setup frontend browser serve demo-sim test lint

# What the service needs; `setup` adds what the tests need (Chromium).
install: $(STAMPS)/python frontend/dist/index.html
setup: install browser

$(STAMPS)/python: pyproject.toml setup.py $(COMPILED)
	$(PYTHON) -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	@mkdir -p $(STAMPS) && touch $@

# The web UI: TypeScript built by Vite into frontend/dist, which the server serves at /.
frontend: frontend/dist/index.html
frontend/node_modules/.package-lock.json: frontend/package-lock.json
	cd frontend && npm ci --no-audit --no-fund --silent
frontend/dist/index.html: frontend/node_modules/.package-lock.json $(UI_SOURCES)
	cd frontend && npm run --silent build

# The browser tests drive Debian's Chromium (Playwright cannot download its own browser here).
browser:
	@test -x $(CHROMIUM) || (apt-get update -qq && apt-get install -y -qq chromium)

serve: install
	dogbo serve

demo-sim: install
	dogbo sim --space raibert5d --params default --profile paper5d --seconds 30

lint: install
	$(PYTHON) -m ruff check backend sim_workers tests benchmarks
	cd frontend && npm run --silent typecheck

test: setup lint
	cd frontend && npm run --silent test
	$(PYTHON) -m pytest -q
