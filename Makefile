# The two commands of the quick start: `make run` (the main job) and `make test` (the suite).
# Both create .venv and install the project into it on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/mbot-lab tui

# one test process per core (pytest-xdist): the suite is mostly simulations and replays
test: $(STAMP)
	HYPOTHESIS_PROFILE=ci $(BIN)/python -m pytest -n auto

bench: $(STAMP)
	$(BIN)/mbot-lab bench slam --json

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis build *.egg-info
