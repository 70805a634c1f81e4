# Two set-up commands: `make demo` (install + run the main job) and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
TORCH  ?= torch==2.13.0
export MUJOCO_GL ?= egl

.PHONY: demo test bench lint sysdeps install install-test assets clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# torch is installed on its own first, pinned, so the range in pyproject.toml never
# pulls a multi-GB CUDA build.
$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --disable-pip-version-check "$(TORCH)"
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e .
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test,ray,vlm]'
	touch $@

install: $(VENV)/.installed
install-test: $(VENV)/.installed-test

sysdeps:
	@bash scripts/ensure_sysdeps.sh

assets: install
	$(BIN)/seededgrasp assets ensure

demo: install sysdeps assets
	$(BIN)/seededgrasp demo --out demo_out

test: install-test sysdeps
	$(BIN)/python -m ruff check src tests benchmarks
	$(BIN)/python -m pytest -q

bench: install sysdeps
	$(BIN)/python benchmarks/run_all.py --out benchmarks/results

lint: install-test
	$(BIN)/python -m ruff check src tests benchmarks
	$(BIN)/python -m ruff format --check src tests benchmarks

clean:
	rm -rf $(VENV) demo_out .pytest_cache
