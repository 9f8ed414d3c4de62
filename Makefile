# drake-singular: the two quick-start commands and their set-up.
#   make demo   the paper's PUMA experiment (Fig. 4) -> out/ (replay.html, figure.png,
#               metrics.json, log.npz)
#   make test   the test suite (installs the package, its test extra and Chromium)
# Each target creates its virtual environment and installs what it needs.

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out
PYTEST_ARGS ?=

.PHONY: demo test venv browser readme-images bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

venv: $(BIN)/python
	rm -rf build  # setuptools reuses build/lib: stale modules would be installed
	$(BIN)/python -m pip install --quiet ".[test]"

demo: $(BIN)/python
	rm -rf build
	$(BIN)/python -m pip install --quiet .
	$(BIN)/drake-singular run elbow_wrist_exit --out $(OUT)

# Debian's Chromium for the replay's browser test (no browser download); skipped
# quietly where apt-get is not available or we are not root.
browser:
	@if [ ! -x /usr/bin/chromium ] && command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ]; then \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) \
	    >/dev/null 2>&1 || echo "warning: could not install chromium; the browser test will skip"; \
	fi

# Non-editable install: the tests use the package as a user gets it (models found
# through package.xml / PackageMap, not the source tree).
test: venv browser
	cd tests && ../$(BIN)/python -m pytest -q -p no:cacheprovider $(PYTEST_ARGS) .

# Regenerates the README's pictures (docs/*.png) from a fresh run of the main job.
readme-images: demo browser
	$(BIN)/python -m pip install --quiet playwright
	$(BIN)/python tools/readme_images.py $(OUT) docs

bench: venv
	$(BIN)/drake-singular bench --json $(OUT)/bench.json --markdown $(OUT)/bench.md

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info
