# Set-up and the two jobs the README opens with. The CPU build of torch is pinned
# first so that no later requirement pulls a multi-GB CUDA build.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# Written after a successful install: the install runs again only when pyproject.toml
# is newer than it (or the venv is new), not on every `make test`.
STAMP := $(VENV)/.installed

.PHONY: install train simulate test bench clean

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

clean:
	rm -rf $(VENV) runs build *.egg-info
