# tow-sil: every set-up step a fresh machine (Python 3.11 + pip) needs.
#   make demo   -> creates .venv, installs, runs the demo (Case 1) and writes runs/demo/
#   make test   -> creates .venv, installs, runs the whole test suite
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

export AMENT_PREFIX_PATH := $(abspath $(VENV))
export RMW_IMPLEMENTATION := rmw_fastrtps_cpp
export FASTDDS_DEFAULT_PROFILES_FILE := $(abspath config/dds/fastdds_loopback.xml)
export FASTRTPS_DEFAULT_PROFILES_FILE := $(abspath config/dds/fastdds_loopback.xml)
# SYSTEM_DEFAULT: any other value makes rmw_fastrtps add transports beyond the loopback profile (docs/interfaces.md)
export ROS_AUTOMATIC_DISCOVERY_RANGE := SYSTEM_DEFAULT
export NUMBA_CACHE_DIR := $(abspath $(VENV)/numba_cache)

.PHONY: venv demo test lint bench mutation clean browser

$(STAMP): requirements.txt src/tow_sim/setup.py src/tow_autopilot/setup.py src/tow_msgs_py/setup.py src/tow_runtime/setup.py
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip==24.3.1
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation --use-pep517 -e src/tow_msgs_py -e src/tow_runtime -e src/tow_autopilot -e src/tow_sim
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m tow_sim.warmup
	$(BIN)/tow-sil demo --out runs/demo --overwrite

# headless Chromium for tests/test_browser.py (Debian's package; nothing to do when present)
browser:
	@command -v chromium >/dev/null 2>&1 || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }
	@command -v chromium >/dev/null 2>&1 || { echo "make: chromium could not be installed (apt-get install -y chromium, as root)"; exit 1; }

test: $(STAMP) browser
	$(BIN)/python -m tow_sim.warmup
	$(BIN)/python -m pytest -q -n 2 -m "not network" tests
	$(BIN)/python -m pytest -q -n 1 -m network tests

# ruff (ruff.toml) and the import layers; both also run inside `make test` (tests/test_lint.py)
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q tests/test_lint.py

bench: $(STAMP)
	$(BIN)/python bench/run_all.py

# mutation testing of the pure cores (not part of make test; hours for all modules on 2 cores):
#   make mutation MODULES="tow_autopilot/core/scas.py tow_sim/core/reel.py" JOBS=2
MODULES ?=
JOBS ?= 2
$(VENV)/.mutation: $(STAMP) requirements-mutation.txt
	$(BIN)/python -m pip install --quiet -r requirements-mutation.txt
	touch $@

mutation: $(VENV)/.mutation
	$(BIN)/python tools/mutation.py --jobs $(JOBS) $(MODULES)

clean:
	rm -rf $(VENV) runs build install log
