# Two commands do all the set-up on a fresh machine with python3 and make:
#   make paper   the paper's experiments: figures, metrics and REPORT.md in out/paper/
#   make test    the whole test suite (including the slow, full-length runs)
# Both create the virtual environment in .venv on first use and reuse it afterwards.

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# Each use installs only what it needs: `make paper` the package alone, `make test` the
# test tools and every optional extra (Ray, Gymnasium, pyarrow ...), so that CI tests them.
BASE_STAMP := $(VENV)/.deps-base
VIDEO_STAMP := $(VENV)/.deps-video
TEST_STAMP := $(VENV)/.deps-test
OUT ?= out/paper
export MUJOCO_GL ?= egl
PIP := $(BIN)/python -m pip install --quiet --disable-pip-version-check

.PHONY: paper paper-video results docs-site test test-fast bench video-demo docs install install-base install-video clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(PIP) --upgrade pip setuptools wheel

$(BASE_STAMP): pyproject.toml | $(BIN)/python
	$(PIP) .
	touch $@

$(VIDEO_STAMP): pyproject.toml | $(BIN)/python
	$(PIP) ".[video]"
	touch $@ $(BASE_STAMP)

$(TEST_STAMP): pyproject.toml | $(BIN)/python
	$(PIP) ".[test,video,docs]"
	touch $@ $(VIDEO_STAMP) $(BASE_STAMP)

# The package itself is reinstalled (non-editable, no dependency changes) on every use,
# so the tests always run against the installed layout, as a user gets it.
# build/ is removed first: setuptools reuses it, and a module deleted from the source would
# otherwise stay in the wheel.
define reinstall_package
	rm -rf build
	$(PIP) --no-deps --no-build-isolation --force-reinstall .
endef

install: $(TEST_STAMP)
	$(reinstall_package)

install-base: $(BASE_STAMP)
	$(reinstall_package)

install-video: $(VIDEO_STAMP)
	$(reinstall_package)

paper: install-base
	$(BIN)/hurex-mj paper --out $(OUT)

# The results tables of docs/results.md and docs/faults.md, from fresh paper and fault-set runs (slow tests fail when they are stale).
results: paper
	$(BIN)/hurex-mj paper --set faults --no-figures --out out/faults
	$(BIN)/hurex-mj results --from $(OUT) --update docs/results.md
	$(BIN)/hurex-mj results --faults out/faults --update docs/faults.md

# The documentation site in site/, warnings as errors (the API reference from the installed package).
docs-site: install
	NO_MKDOCS_2_WARNING=1 DISABLE_MKDOCS_2_WARNING=true $(BIN)/mkdocs build --strict --site-dir site

# The paper set again, with a video per scenario and controller (about 5 minutes).
paper-video: install-video
	$(BIN)/hurex-mj paper --set paper --video --out $(OUT)-video

test: install
	$(BIN)/pytest

test-fast: install
	$(BIN)/pytest -m "not slow"

# The generated tables of the READMEs, from the declarations (tests fail when they are stale).
docs: install
	$(BIN)/hurex-mj schema --update scenarios/README.md
	$(BIN)/hurex-mj sweep-schema --update scenarios/sweeps/README.md
	$(BIN)/hurex-mj params --update docs/parameters.md
	$(BIN)/hurex-mj wire --update docs/bridge.md
	cd / && $(abspath $(BIN))/python -m hurex_mj.analysis.geometry_figure $(abspath docs/geometry.png)
	$(MAKE) install

bench: install
	$(BIN)/hurex-mj bench
	$(BIN)/hurex-mj video --benchmark

video-demo: install-video
	$(BIN)/hurex-mj video nominal_sine --controller ff_pid --duration 20 --out out/video/nominal_sine_ff_pid.mp4

clean:
	rm -rf $(VENV) build *.egg-info out site
