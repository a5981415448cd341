# Two commands do all the set-up on a fresh machine with python3 and make:
#   make paper   the paper's experiments: figures, metrics and REPORT.md in out/paper/
#   make test    the whole test suite (including the slow, full-length runs)
# Both create the virtual environment in .venv on first use and reuse it afterwards.

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
DEPS_STAMP := $(VENV)/.deps-stamp
OUT ?= out/paper
export MUJOCO_GL ?= egl

.PHONY: paper paper-video test test-fast bench video-demo docs install clean

$(DEPS_STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip setuptools wheel
	$(BIN)/python -m pip install --quiet ".[test,video]"
	touch $(DEPS_STAMP)

# The package itself is reinstalled (non-editable, no dependency changes) on every use,
# so the tests always run against the installed layout, as a user gets it.
# build/ is removed first: setuptools reuses it, and a module deleted from the source would
# otherwise stay in the wheel.
install: $(DEPS_STAMP)
	rm -rf build
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation --force-reinstall .

paper: install
	$(BIN)/hurex-mj paper --out $(OUT)

# The paper set again, with a video per scenario and controller (about 5 minutes).
paper-video: install
	$(BIN)/hurex-mj paper --set paper --video --out $(OUT)-video

test: install
	$(BIN)/pytest

test-fast: install
	$(BIN)/pytest -m "not slow"

# The generated tables of the READMEs, from the declarations (tests fail when they are stale).
docs: install
	$(BIN)/hurex-mj schema --update scenarios/README.md
	$(BIN)/hurex-mj sweep-schema --update scenarios/sweeps/README.md
	$(BIN)/hurex-mj params --update README.md
	$(BIN)/hurex-mj wire --update docs/bridge.md
	$(MAKE) install

bench: install
	$(BIN)/hurex-mj bench
	$(BIN)/hurex-mj video --benchmark

video-demo: install
	$(BIN)/hurex-mj video nominal_sine --controller ff_pid --duration 20 --out out/video/nominal_sine_ff_pid.mp4

clean:
	rm -rf $(VENV) build *.egg-info out
