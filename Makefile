# Quick start: `make demo` runs the main job, `make test` runs lint, types and tests.
# Both create .venv and install into it on first use (and again when pyproject.toml changes).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint install clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	# torch first, pinned to the CPU wheel on disk: an open range would pull a CUDA build
	$(BIN)/python -m pip install -q torch==2.13.0
	$(BIN)/python -m pip install -q -e '.[dev,robots,solvers,plots,viz,learn,bags,service,cluster,remote]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/ifrecon demo --out demo-results --force

lint: $(STAMP)
	$(BIN)/ruff check ifrecon tests tools
	$(BIN)/mypy

test: lint
	$(BIN)/pytest -q -m "slow or not slow"

clean:
	rm -rf $(VENV) build dist *.egg-info
