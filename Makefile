# Quick start: `make demo` and `make test` set everything up themselves.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
STAMP := $(VENV)/.installed

.PHONY: demo test bench clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --upgrade pip

# torch is installed first, pinned: an unpinned torch pulls a multi-GB CUDA build.
$(STAMP): $(PY) pyproject.toml
	$(PIP) install "torch==2.13.0"
	$(PIP) install -e ".[rl,test]"
	touch $(STAMP)

# The paper's example, then the shipped agents next to the classical baselines (no training).
demo: $(STAMP)
	$(VENV)/bin/flexarm compare --out out/compare
	$(VENV)/bin/flexarm evaluate --pretrained --controllers fl composite pd zv zvd --out out/evaluate

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) benchmarks/bench_simulator.py

clean:
	rm -rf $(VENV) build *.egg-info
