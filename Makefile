# Quick start: `make demo` and `make test` set everything up themselves.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
STAMP := $(VENV)/.installed
# torch is installed first, pinned: on PyPI an unpinned torch (and, on x86-64, even a pinned one)
# is a multi-GB CUDA build. Where pip finds no local CPU wheel, give PyTorch's CPU index:
#   make demo TORCH_INDEX=https://download.pytorch.org/whl/cpu
TORCH_INDEX ?=

.PHONY: demo evaluate test test-slow test-all lint docs warmup bench sweep clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --upgrade pip

# What each job installs: the demo the agents (torch, SB3), CasADi and matplotlib; the tests
# add the test tools, Ray, rl-zoo3 and MuJoCo (a peer env of the benchmarks); the docs MkDocs.
DEMO_STAMP := $(VENV)/.installed-demo
$(DEMO_STAMP): $(PY) pyproject.toml
	$(PIP) install "torch==2.13.0" $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX))
	$(PIP) install -e ".[rl,plot,optimal]"
	touch $(DEMO_STAMP)

$(STAMP): $(DEMO_STAMP)
	$(PIP) install -e ".[rl,test,optimal,sweep,zoo,bench]"
	touch $(STAMP)

# Compile (or load) the simulator kernels once, with a message, before the jobs that use them.
warmup: $(DEMO_STAMP)
	$(VENV)/bin/flexarm warmup --jobs 2

# The paper's example, the chain arms' controllers, then the shipped agents next to the classical
# baselines on the nominal step (no training, no plan to solve: the package ships them).
demo: warmup
	$(VENV)/bin/flexarm compare --out out/compare
	$(VENV)/bin/flexarm compare --arm two-link --out out/compare
	$(VENV)/bin/flexarm evaluate --pretrained --cases nominal --controllers fl composite pd zvd time_optimal \
		--out out/demo

# Every shipped agent and classical baseline on every evaluation case (payloads, targets, noise,
# unmodelled modes): several minutes.
evaluate: warmup
	$(VENV)/bin/flexarm evaluate --pretrained --controllers fl composite pd zv zvd time_optimal --out out/evaluate

# The quick-start test command: everything but the tests marked slow (CLI subprocesses, Ray,
# long rollouts and references), on both cores (pytest-xdist); under 5 minutes from a cold start.
# One BLAS thread per worker: two workers on two cores with BLAS threads of their own oversubscribe
# them, and small dense solves then run tens of times slower.
test: $(STAMP) warmup
	OPENBLAS_NUM_THREADS=1 $(PY) -m pytest -q -n 2 --dist loadgroup -m "not slow"

# The tests marked slow (CI runs them after `make test`; the Ray tests form one group on one worker).
test-slow: $(STAMP) warmup
	OPENBLAS_NUM_THREADS=1 $(PY) -m pytest -q -n 2 --dist loadgroup -m slow

# The whole suite in one run (what CI covers, in two parts).
test-all: $(STAMP) warmup
	OPENBLAS_NUM_THREADS=1 $(PY) -m pytest -q -n 2 --dist loadgroup

# The sweep of the README: SAC and TD3 x 3 seeds at a small budget on an embedded Ray (about
# 2 min here); its table and plots land in runs/sweeps/smoke/. Re-running continues it.
sweep: $(STAMP) warmup
	$(VENV)/bin/flexarm sweep agents/sweep/configs/smoke.yml --out runs/sweeps $(if $(wildcard runs/sweeps/smoke/sweep.yml),--resume)

lint: $(STAMP)
	$(VENV)/bin/ruff check .

DOCS_STAMP := $(VENV)/.docs-installed
$(DOCS_STAMP): $(PY) pyproject.toml
	$(PIP) install -e ".[docs]"
	touch $(DOCS_STAMP)

# The documentation site into site/ (strict: any warning fails the build).
docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

bench: $(STAMP)
	$(PY) benchmarks/bench_simulator.py

clean:
	rm -rf $(VENV) build *.egg-info
