# Two set-up commands: `make demo` (install + run the main job) and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
TORCH  ?= torch==2.13.0
export MUJOCO_GL ?= egl

.PHONY: demo test test-lowest bench results lint sysdeps sysdeps-test install install-test assets clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# torch is installed on its own first, pinned, so the range in pyproject.toml never
# pulls a multi-GB CUDA build.
$(VENV)/.installed: pyproject.toml constraints.txt | $(BIN)/python
	$(BIN)/python -m pip install --quiet --disable-pip-version-check "$(TORCH)"
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e .
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[test,ray,vlm,serve]'
	touch $@

install: $(VENV)/.installed
install-test: $(VENV)/.installed-test

sysdeps:
	@bash scripts/ensure_sysdeps.sh

# the tests also drive a real headless browser over the HTML 3D view
sysdeps-test:
	@bash scripts/ensure_sysdeps.sh chromium

assets: install
	$(BIN)/seededgrasp assets ensure

# PROMPT="hold the mug by its handle" GRIPPER=franka_panda make demo
demo: install sysdeps assets
	$(BIN)/seededgrasp demo --out demo_out $(if $(PROMPT),--prompt "$(PROMPT)") $(if $(GRIPPER),--gripper $(GRIPPER))

test: install-test sysdeps sysdeps-test
	$(BIN)/python -m ruff check src tests benchmarks
	$(BIN)/lint-imports  # the layers of docs/architecture.md (pyproject.toml [tool.importlinter])
	$(BIN)/python -m pytest -q

# the dependency floors of pyproject.toml, tested once in a throw-away venv (outside the repo)
test-lowest: sysdeps sysdeps-test
	bash scripts/test_lowest_deps.sh

bench: install sysdeps
	$(BIN)/python benchmarks/run_all.py --out benchmarks/results

# docs/RESULTS.md from measured outputs. Plain `make results` rebuilds it from the inputs
# saved in results/ (works on a clean clone); with DATASET=DIR RUN=DIR EVALS="DIR ..."
# ABLATIONS="NAME=DIR ..." it reads those, saves their small files into results/ and rebuilds.
RESULTS_LIVE = $(or $(DATASET),$(RUN),$(EVALS),$(ABLATIONS))
results: install
	$(BIN)/python scripts/results.py $(if $(RESULTS_LIVE),$(if $(DATASET),--dataset $(DATASET)) $(if $(RUN),--run $(RUN)) $(if $(EVALS),--eval $(EVALS)) $(if $(ABLATIONS),--ablation $(ABLATIONS)) --save-inputs results,--inputs results)

lint: install-test
	$(BIN)/python -m ruff check src tests benchmarks
	$(BIN)/python -m ruff format --check src tests benchmarks
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) demo_out .pytest_cache
