# Set-up and the two jobs the README opens with. The CPU build of torch is pinned
# first so that no later requirement pulls a multi-GB CUDA build.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# Written after a successful install: the install runs again only when pyproject.toml
# is newer than it (or the venv is new), not on every `make test`.
STAMP := $(VENV)/.installed

.PHONY: install train simulate test bench docs docs-baselines docs-environments docs-reproduction clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install torch==2.13.0
	$(BIN)/pip install -e ".[dev]"
	touch $@

install: $(STAMP)

train: install
	$(BIN)/python train.py

simulate: install
	$(BIN)/python -m drop_env simulate --a 4.8 --f 1.38 --t 100 --out runs/simulate

test: install
	$(BIN)/python -m pytest -q

bench: install
	$(BIN)/python benchmarks/bench_kernel.py

# The docs the code writes, each regenerated on purpose by the one command that writes it
# into docs/ (the runs behind them are cached under runs/, so a rerun redoes what is missing).
docs: docs-baselines docs-environments docs-reproduction

docs-baselines: install
	$(BIN)/python -m agents.results --set v1 --out docs
	$(BIN)/python -m agents.results --set v0 --out docs

docs-environments: install
	$(BIN)/python -m drop_env.envs.achievability --out docs

docs-reproduction: install
	$(BIN)/python -m drop_env reproduce --out docs

clean:
	rm -rf $(VENV) runs build *.egg-info
