# One-command set-up: `make demo` and `make test` both build the environment first.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
GL_DEBS := libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgbm1
# The studio's browser tests drive Debian's chromium (Playwright never downloads a browser).
BROWSER_DEBS := chromium
# meshoptimizer (the studio's quick-frame skin) is published as source: pip builds it with these.
BUILD_DEBS := g++ python3-dev
OUT    ?= out

.PHONY: setup demo lint test bench docs dist clean gl-libs gltf-validator

setup: gl-libs $(STAMP) gltf-validator

# Khronos's glTF validator and three.js (npm), which the export tests run on the .glb files
# (the validator with node, three.js in chromium) when they are there, and face-api (its
# expression model and face detector inside the package) that `faces bench expressions`
# scores the rendered expressions with in chromium; without npm the set-up goes on and
# those checks are skipped.
GLTF_VALIDATOR := $(VENV)/node/node_modules/gltf-validator
THREE_JS := $(VENV)/node/node_modules/three
FACE_API := $(VENV)/node/node_modules/@vladmandic/face-api
NPM_PACKAGES := gltf-validator@2.0.0-dev.3.10 three@0.187.0 @vladmandic/face-api@1.7.15
gltf-validator: $(STAMP)
	@test -d $(GLTF_VALIDATOR) -a -d $(THREE_JS) -a -d $(FACE_API) || ! command -v npm >/dev/null 2>&1 || \
	  npm install --silent --no-audit --no-fund --prefix $(VENV)/node $(NPM_PACKAGES) >/dev/null 2>&1 || \
	  echo "note: could not install gltf-validator, three and face-api with npm; the glTF validation, three.js and expression classifier tests will be skipped"

# Headless OpenGL (EGL + Mesa llvmpipe) comes from Debian packages, not from PyPI.
gl-libs:
	@missing=""; for p in $(GL_DEBS) $(BROWSER_DEBS) $(BUILD_DEBS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "Installing Debian packages for headless OpenGL, the browser tests and building meshoptimizer:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO="sudo"; \
	  ( $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing ) || \
	  { echo "ERROR: could not install$$missing. Install them with your package manager (apt-get install$$missing) and run make again."; exit 1; }; \
	fi

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip >/dev/null 2>&1 || true
	$(BIN)/pip install -q -e '.[dev]'
	@touch $(STAMP)

demo: setup
	$(BIN)/faces demo --out $(OUT)/demo
	mkdir -p $(OUT) && cd $(OUT) && $(abspath $(BIN))/faces perform

# ruff (rules in pyproject.toml), the import contracts (the layering, [tool.importlinter]) and
# the documentation site built strictly (a broken link, anchor or page fails).
lint: setup
	$(BIN)/ruff check .
	$(BIN)/lint-imports
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

# The documentation site (mkdocs.yml, pages under docs/) into site/.
docs: setup
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict
	@echo "the documentation is in site/: open site/index.html"

test: setup lint
	$(BIN)/python -m pytest -n 2 --dist loadgroup

bench: setup
	$(BIN)/faces bench all

# The sdist and the wheel, into dist/ (the wheel is built from the sdist, so both are
# complete). Built with the environment's own setuptools: nothing is fetched.
dist: setup
	rm -rf dist
	$(BIN)/python -m build --no-isolation --outdir dist .

clean:
	rm -rf $(VENV) $(OUT) site build dist *.egg-info
