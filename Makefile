# Build, test and demo entry points. This file (with mission_common/testing.py for pytest) is the
# one place where the run environment is set.

VENV ?= .venv
PYTHON ?= python3.11
PACKAGES := mission_common task_server agent_sim mission_planner mission_dashboard

VENV_ABS := $(abspath $(VENV))
BIN := $(VENV_ABS)/bin

# --- environment ----------------------------------------------------------------------------
# DDS traffic stays on this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
# One domain per make run (1..100) so that parallel runs do not see each other's nodes;
# override with `make ROS_DOMAIN_ID=N ...` or from the environment.
ifeq ($(origin ROS_DOMAIN_ID),undefined)
ROS_DOMAIN_ID := $(shell echo $$(( $$$$ % 100 + 1 )))
endif
export ROS_DOMAIN_ID
# The ROS wheels do not set it: ament_index_python finds the pip-installed packages here.
export AMENT_PREFIX_PATH := $(VENV_ABS)
export MPLBACKEND := Agg
export PATH := $(BIN):$(PATH)
# Set by the ROS wheels' bootstrap in the processes it prepared; let this venv's python prepare
# its own library path.
unexport _ROS_WHEELS_BOOTSTRAP_COMPLETE

# Package sources (not the in-tree build output pip leaves behind).
SOURCES := $(shell find $(addprefix src/,$(PACKAGES)) \
	\( -name build -o -name '*.egg-info' -o -name __pycache__ \) -prune -o -print 2>/dev/null)

VENV_STAMP := $(VENV)/.requirements.stamp
INSTALL_STAMP := $(VENV)/.install.stamp
BROWSER_STAMP := $(VENV)/.browser.stamp

.PHONY: help venv install browser nav2-msgs demo test test-fast colcon-test lint bench policies \
	params maps clean

help:
	@echo 'make venv      create $(VENV) ($(PYTHON)) and install requirements.txt'
	@echo 'make install   pip-install the five packages into $(VENV)'
	@echo "make browser   apt-get install chromium + chromium-driver (the dashboard's browser tests)"
	@echo 'make demo      run the one-process mission stack (mission) with default parameters'
	@echo 'make test      ruff check + colcon test of a built copy + the whole pytest suite'
	@echo 'make test-fast ruff check + the pure tests (no ROS context, no processes): the edit loop'
	@echo 'make colcon-test  colcon build and colcon test of a copy of src/, as on a Jazzy install'
	@echo 'make nav2-msgs build Nav2'"'"'s NavigateToPose interface into $(VENV) (action tests)'
	@echo 'make bench     run bench/bench_*.py and bench/soak.py (the helpers are modules)'
	@echo 'make policies  regenerate the shipped policies'
	@echo 'make params    regenerate the per-node params files from the parameter dataclasses'
	@echo 'make maps      regenerate the shipped maps (src/mission_planner/maps)'
	@echo 'make clean     remove build output (keeps $(VENV))'

venv: $(VENV_STAMP)

$(VENV_STAMP): requirements.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -r requirements.txt
	touch $@

install: $(INSTALL_STAMP)

# Non-editable, like a real install: data files land in $(VENV)/share and $(VENV)/lib/<pkg>.
$(INSTALL_STAMP): $(VENV_STAMP) $(SOURCES)
	rm -rf $(addsuffix /build,$(addprefix src/,$(PACKAGES))) src/*/*.egg-info
	$(BIN)/pip install --no-deps --no-build-isolation --force-reinstall --quiet \
		$(addprefix ./src/,$(PACKAGES))
	rm -rf $(addsuffix /build,$(addprefix src/,$(PACKAGES))) src/*/*.egg-info
	touch $@

# The dashboard's browser tests drive the distribution's Chromium (Selenium, requirements.txt);
# installed once (as root, as in CI), only when either program is missing.
browser: $(BROWSER_STAMP)

$(BROWSER_STAMP): $(VENV_STAMP)
	command -v chromium >/dev/null && command -v chromedriver >/dev/null || { \
		apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
			--no-install-recommends chromium chromium-driver; }
	touch $@

# `make demo MAP=warehouse.yaml` (or office.yaml, cave.yaml, a map_server YAML): on a map.
demo: install
	$(BIN)/mission $(if $(MAP),--ros-args -p map_file:=$(MAP) -p random_tasks:=6)

lint: venv
	$(BIN)/ruff check .

# Nav2's NavigateToPose interface from tools/nav2_msgs, built once (cached by its stamp); the
# action-path tests skip where it cannot be built (no cmake or g++).
NAV2_MSGS_STAMP := $(VENV)/.nav2_msgs.stamp
NAV2_MSGS_BUILD := build/nav2_msgs

nav2-msgs: $(NAV2_MSGS_STAMP)

$(NAV2_MSGS_STAMP): $(VENV_STAMP) requirements-nav2.txt $(wildcard tools/nav2_msgs/* tools/nav2_msgs/action/*)
	command -v cmake >/dev/null && command -v g++ >/dev/null || { \
		apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
			--no-install-recommends cmake g++; }
	$(BIN)/pip install -r requirements-nav2.txt
	rm -rf $(NAV2_MSGS_BUILD)
	cmake -S tools/nav2_msgs -B $(NAV2_MSGS_BUILD) -DCMAKE_PREFIX_PATH=$(VENV_ABS) \
		-DPython3_EXECUTABLE=$(BIN)/python -DCMAKE_INSTALL_PREFIX=$(VENV_ABS) -DBUILD_TESTING=OFF
	$(MAKE) -C $(NAV2_MSGS_BUILD) -j2 install
	touch $@

# pytest last: its summary closes the output.
test: install browser nav2-msgs
	$(BIN)/ruff check .
	$(MAKE) --no-print-directory colcon-test
	$(BIN)/pytest

# The pure tests: no rclpy context, no other process, no package checks.
FAST_TESTS := $(addsuffix /test,$(addprefix src/,$(PACKAGES))) tests/test_contract.py
test-fast: venv
	$(BIN)/ruff check .
	$(BIN)/pytest -q -m 'not ros and not slow and not multiprocess and not linter' $(FAST_TESTS)

# colcon's own run of the packages' tests (the ones of mission_common and task_server: the
# other two run in pytest) in a copy of src/ built outside this repository, so that none of its
# configuration is read; `colcon test-result` fails on a failed or missing test.
COLCON_TESTED := mission_common task_server
colcon-test: install
	@set -e; ws=$$(mktemp -d /tmp/colcon-ws.XXXXXX); trap 'rm -rf "$$ws"' EXIT; \
	mkdir -p "$$ws/src"; cp -r $(addprefix src/,$(PACKAGES)) "$$ws/src/"; \
	find "$$ws/src" \( -name build -o -name '*.egg-info' -o -name __pycache__ \
		-o -name .pytest_cache -o -name .hypothesis \) -prune -exec rm -rf {} +; \
	cd "$$ws"; export COLCON_HOME="$$ws/colcon_home"; \
	$(BIN)/colcon build --event-handlers console_direct+ > build.log 2>&1 \
		|| { tail -50 build.log; exit 1; }; \
	$(BIN)/colcon test --paths $(addprefix src/,$(COLCON_TESTED)) \
		--event-handlers console_direct+ > test.log 2>&1 || { tail -50 test.log; exit 1; }; \
	rc=0; $(BIN)/colcon test-result --all > result.log || rc=$$?; cat result.log; \
	[ $$rc -eq 0 ] && ! grep -q 'Summary: 0 tests' result.log

bench: install
	@set -e; for f in bench/bench_*.py bench/soak.py; do \
		[ -e "$$f" ] || continue; \
		echo "== $$f"; $(BIN)/python "$$f"; \
	done

policies: install
	$(BIN)/mission-planner ship --out src/mission_planner/mission_planner/shipped_policies

# The per-node params files are generated from the parameter dataclasses.
params: venv
	$(BIN)/python tools/write_params_files.py

maps: venv
	$(BIN)/python tools/write_maps.py

clean:
	rm -rf build install log $(INSTALL_STAMP) \
		$(addsuffix /build,$(addprefix src/,$(PACKAGES))) src/*/*.egg-info
