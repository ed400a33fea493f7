# Build and test of the TAEM guidance stack (ROS 2 Jazzy from PyPI wheels).
#
#   make venv    .venv/ with the pinned wheels (skipped when up to date)
#   make build   colcon build of msg_defs/ (taem_msgs) and the root package, then the numba kernels
#   make test    build, then pytest on test/          <- THE test command
#   make test-fast  build, then the core tests only (no ROS processes, no campaigns): about 2 minutes
#   make docs    regenerate docs/parameters.md and docs/command-line.md from the code
#   make bench   build, then bench/run_all.py (if present)
#   make fly     build, then .venv/bin/taem fly $(FLY_ARGS)
#   make clean   remove build/ install/ log/ (keeps .venv/; see distclean)
#
# Every step is guarded by a stamp file, so a second `make test` only runs
# pytest. See shared/ROS2_FROM_PYPI.md for why the steps look like this.
#
# Each build step prints one line (what it does and how long it took) and
# writes the tools' full output to log/make-<step>.log; a failing step shows
# where its log is and the log's last lines. `make VERBOSE=1 ...` also shows
# the output as it comes. Steps that are up to date print nothing.

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := test
.DELETE_ON_ERROR:

# Interpreter that creates the venv; the ROS wheels are built for CPython 3.11.
PYTHON ?= python3
PYTEST_ARGS ?=
# pytest-xdist workers (0: one process, the default). Each worker takes whole test files (a file's
# module fixtures, such as a test Dask cluster, start once); the ROS tests reserve domain ids across
# processes (test/conftest.py), so two workers never share one. `make test-fast TEST_WORKERS=2` halves
# the core tests' time; the ROS tests' timing (lockstep answers, live clients) is not made for a
# second worker's load on 2 cores (docs/development.md), so make test stays on one.
TEST_WORKERS ?= 0
XDIST := -n $(TEST_WORKERS) --dist loadfile
FLY_ARGS ?=
VERBOSE ?= 0
export VERBOSE

ROOT := $(CURDIR)
VENV := $(ROOT)/.venv
VPY := $(VENV)/bin/python
PYVER := python3.11

# Never let a ROS process of this project talk beyond the loopback interface.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
# SLSQP's small dense algebra gains nothing from OpenBLAS threads, and their spinning
# slows the solve and the nodes beside it 2-3x on a busy 2-core machine (bench/).
export OPENBLAS_NUM_THREADS ?= 1

# tools/make_step.sh LOG DESCRIPTION COMMAND...: one quiet, timed step.
STEP := tools/make_step.sh
LOG_DIR := log

VENV_STAMP := $(VENV)/.stamp-venv
EDITABLE_STAMP := $(VENV)/.stamp-editable
MSGS_STAMP := build/.stamp-taem_msgs
PKG_STAMP := build/.stamp-taem_guidance
KERNELS_STAMP := build/.stamp-kernels
# The live view's tests use a Foxglove WebSocket client from npm (test/foxglove_client); without
# npm they skip, saying why.
NODE_CLIENT := test/foxglove_client
NODE_CLIENT_STAMP := $(NODE_CLIENT)/node_modules/.stamp-npm
TEST_DEPS := build $(if $(shell command -v npm 2>/dev/null),$(NODE_CLIENT_STAMP))

REQUIREMENTS := requirements/build.txt requirements/ros.txt requirements/py.txt \
                requirements/constraints.txt
# Everything that ends up in install/taem_guidance (the `source
# install/setup.bash` / `ros2 run` view); .venv sees sources live (editable).
PKG_SOURCES := package.xml setup.py setup.cfg resource/taem_guidance \
               $(shell find taem_guidance taem_sim config -type f \
                       \( -name '*.py' -o -name '*.yaml' -o -name '*.json' \) 2>/dev/null)
# A top-level package appearing later needs a new editable install.
EDITABLE_SOURCES := setup.py setup.cfg package.xml \
                    $(wildcard taem_guidance/__init__.py taem_sim/__init__.py)

# colcon and CMake see only the venv as the underlay, even when the caller
# has sourced install/setup.bash or another ROS environment. (colcon warns that
# the venv has no local_setup.* files; that is expected.) Our MAKEFLAGS are
# dropped so that CMake's make picks its own -j and does not print
# "Entering directory" for every step.
COLCON_ENV := env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL \
              PATH="$(VENV)/bin:$$PATH" VIRTUAL_ENV="$(VENV)" \
              CMAKE_PREFIX_PATH="$(VENV)" AMENT_PREFIX_PATH="$(VENV)" \
              COLCON_PREFIX_PATH= PYTHONPATH=
COLCON_BUILD := $(VENV)/bin/colcon --log-base log build --base-paths msg_defs . \
                --build-base build --install-base install \
                --event-handlers console_cohesion+ status- desktop_notification-
# Absolute RPATH: the message libraries find each other without
# LD_LIBRARY_PATH (the remaining dlopen() case is handled by the venv hook,
# see tools/venv_workspace_hook.py).
MSGS_CMAKE_ARGS := -DCMAKE_INSTALL_RPATH=$(ROOT)/install/taem_msgs/lib \
                   -DCMAKE_BUILD_WITH_INSTALL_RPATH=ON \
                   -DPython3_EXECUTABLE=$(VPY) -DBUILD_TESTING=OFF

.PHONY: venv build test test-fast docs bench fly trained-laws clean distclean

venv: $(VENV_STAMP)

$(VENV_STAMP): $(REQUIREMENTS) tools/fix_ros_wheel_cmake_exports.py $(STEP)
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else \
	  "error: the ROS 2 Jazzy wheels need CPython 3.11, $(PYTHON) is " + sys.version.split()[0])'
	@# (Re)create only a missing or broken venv; pip then syncs it to the pins.
	@$(STEP) $(LOG_DIR)/make-venv.log \
	  "$(if $(wildcard $(VPY)),updating,creating) the environment (.venv/, pinned wheels)" \
	  bash -euo pipefail -c ' \
	    $(VPY) -m pip --version >/dev/null 2>&1 || $(PYTHON) -m venv --clear $(VENV); \
	    $(VPY) -m pip install --quiet -r requirements/build.txt; \
	    $(VPY) -m pip install --quiet -r requirements/ros.txt -r requirements/py.txt \
	      -c requirements/constraints.txt; \
	    $(VPY) tools/fix_ros_wheel_cmake_exports.py'
	@touch $@

# (The empty recipe keeps make from saying "Nothing to be done" when up to date.)
build: $(KERNELS_STAMP)
	@:

$(MSGS_STAMP): $(VENV_STAMP) tools/venv_workspace_hook.py $(shell find msg_defs -type f)
	@$(STEP) $(LOG_DIR)/make-taem_msgs.log "building the interfaces (taem_msgs, colcon)" \
	  bash -euo pipefail -c ' \
	    $(COLCON_ENV) $(COLCON_BUILD) --packages-select taem_msgs --cmake-args $(MSGS_CMAKE_ARGS); \
	    $(VPY) tools/venv_workspace_hook.py install --workspace $(ROOT)'
	@touch $@

# numba checks only the defining file of a cached function, not the kernels it
# inlines from other modules, so any source change drops every cached kernel.
$(PKG_STAMP): $(MSGS_STAMP) $(PKG_SOURCES)
	@find taem_sim taem_guidance -name '*.nbi' -delete -o -name '*.nbc' -delete
	@$(STEP) $(LOG_DIR)/make-taem_guidance.log "building the package (taem_guidance, colcon)" \
	  $(COLCON_ENV) $(COLCON_BUILD) --packages-select taem_guidance
	@touch $@

# Editable install: .venv/bin/{taem,sim_node,guidance_node,recorder_node}
# run the working tree's modules without sourcing anything.
# (After the colcon step, never beside it under make -j: both run setup.py.)
$(EDITABLE_STAMP): $(VENV_STAMP) $(EDITABLE_SOURCES) | $(PKG_STAMP)
	@$(STEP) $(LOG_DIR)/make-editable.log "installing the commands (.venv/bin/taem, editable)" \
	  env PYTHONPATH= $(VPY) -m pip install --quiet --no-deps --no-build-isolation -e $(ROOT)
	@touch $@

# The first call of a numba kernel compiles it (about a minute for the guidance's, on 2 cores),
# or loads it from __pycache__: compiled here once per change, no node or flight waits for it.
$(KERNELS_STAMP): $(PKG_STAMP) $(EDITABLE_STAMP) tools/compile_kernels.py
	@$(STEP) $(LOG_DIR)/make-kernels.log "compiling the numba kernels (once per source change)" \
	  env PYTHONPATH= $(VPY) tools/compile_kernels.py
	@touch $@

$(NODE_CLIENT_STAMP): $(NODE_CLIENT)/package.json $(NODE_CLIENT)/package-lock.json $(STEP)
	@$(STEP) $(LOG_DIR)/make-node-client.log "installing the Foxglove test client (npm ci, $(NODE_CLIENT))" \
	  npm ci --prefix $(NODE_CLIENT) --no-audit --no-fund
	@touch $@

test: $(TEST_DEPS)
	$(VPY) -m pytest test/ $(XDIST) $(PYTEST_ARGS)

# The numerical core's tests: no ROS process, no campaign (the markers of pytest.ini).
test-fast: $(TEST_DEPS)
	$(VPY) -m pytest test/ -m "not ros and not campaign" $(XDIST) $(PYTEST_ARGS)

docs: build
	$(VPY) tools/reference_docs.py

bench: build
	@if [ -f bench/run_all.py ]; then \
	  set -x; $(VPY) bench/run_all.py; \
	else \
	  echo "make bench: bench/run_all.py does not exist yet, nothing to run"; \
	fi

fly: build
	$(VENV)/bin/taem fly $(FLY_ARGS)

# The shipped trained fallback laws (fallback_law: trained; bench/trained_law.py compares them):
# the neural one is config/trained_law.json. About 1 and 0.5 min of CPU each.
trained-laws: build
	$(VENV)/bin/taem law train --form neural --neurons 4 --dispersions config/dispersions.yaml --cases 12 \
	  --seed 0 --max-iterations 100 --out config/trained_law.json
	$(VENV)/bin/taem law train --form polynomial --degree 2 --dispersions config/dispersions.yaml --cases 12 \
	  --seed 0 --max-iterations 100 --out config/trained_law_polynomial.json

clean:
	rm -rf build install log taem_guidance.egg-info .pytest_cache

distclean: clean
	rm -rf $(VENV)
