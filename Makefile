# Set-up and the two jobs the README opens with. torch is installed first, on its own
# line, so that the build is the one you choose (TORCH) and no later requirement pulls
# another: `make train TORCH="torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu"`
# for the CPU build where pip's default index would give the CUDA one (README, Set-up).
PY ?= python3
VENV ?= .venv
TORCH ?= torch==2.13.0
BIN := $(VENV)/bin
# Written after a successful install: an install runs again only when pyproject.toml is
# newer than its stamp (or the venv is new), not on every `make train` or `make test`.
# `make train` needs the rl extra only; `make test` adds the rest of dev (video, zoo, ray).
RL_STAMP := $(VENV)/.installed-rl
DEV_STAMP := $(VENV)/.installed-dev

# One step of the default env, single and batched (64 members: the chunked path on up to
# 16 cores), so numba compiles both kernel paths now and caches them; train.py then
# loads them instead of compiling.
WARM := import gymnasium as gym, drop_env; \
e = gym.make("drop_env/DropPolygon-v1"); e.reset(seed=0); e.step(e.action_space.sample()); \
v = gym.make_vec("drop_env/DropPolygon-v1", num_envs=64, vectorization_mode="vector_entry_point"); \
v.reset(seed=0); v.step(v.action_space.sample())

.PHONY: install install-dev train simulate test bench docs docs-baselines docs-environments docs-reproduction \
	docs-scores docs-transitions clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip

$(RL_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install $(TORCH)
	$(BIN)/pip install -e ".[rl]"
	$(BIN)/python -c '$(WARM)'
	touch $@

$(DEV_STAMP): $(RL_STAMP)
	$(BIN)/pip install -e ".[dev]"
	touch $@

install: $(RL_STAMP)

install-dev: $(DEV_STAMP)

train: install
	$(BIN)/python train.py

simulate: install
	$(BIN)/python -m drop_env simulate --a 4.8 --f 1.38 --t 100 --out runs/simulate

test: install-dev
	$(BIN)/python -m pytest -q

bench: install
	$(BIN)/python benchmarks/bench_kernel.py

# The docs the code writes, each regenerated on purpose by the one command that writes it
# into docs/ (the runs behind them are cached under runs/, so a rerun redoes what is missing).
docs: docs-baselines docs-environments docs-reproduction docs-scores docs-transitions

docs-baselines: install
	$(BIN)/python -m agents.results --set v1 --out docs
	$(BIN)/python -m agents.results --set v0 --out docs

docs-environments: install
	$(BIN)/python -m drop_env.envs.achievability --out docs

docs-reproduction: install
	$(BIN)/python -m drop_env reproduce --out docs

# The score tables (docs/data/scores) from the v1 study's data and the v2 references; the
# ids' reward_threshold in drop_env/envs/__init__.py is the tables' (tests/test_scores.py).
docs-scores: install
	$(BIN)/python -m drop_env.envs.references --seeds 32 --oracle-seeds 128 --out runs/refs --json
	mkdir -p docs/data/references && cp runs/refs/references.json docs/data/references/
	$(BIN)/python -m agents.studies.scores --out docs/data/scores

# The transition map (docs/TRANSITIONS.md, docs/data/transitions); its chunks (the map, the
# CMA-ES searches, every episode) are cached outside docs/
docs-transitions: install
	$(BIN)/python -m agents.transitions --seeds 8 --out docs --cache runs/transitions/cache

clean:
	rm -rf $(VENV) runs build *.egg-info
