# Build, test and demo entry points. This file (with mission_common/testing.py for pytest) is the
# one place where the run environment is set.

VENV ?= .venv
PYTHON ?= python3.11
PACKAGES := mission_common task_server agent_sim mission_planner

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

.PHONY: help venv install nav2-msgs demo test lint bench policies params clean

help:
	@echo 'make venv      create $(VENV) ($(PYTHON)) and install requirements.txt'
	@echo 'make install   pip-install the four packages into $(VENV)'
	@echo 'make demo      run the one-process mission stack (mission) with default parameters'
	@echo 'make test      ruff check + the whole pytest suite'
	@echo 'make nav2-msgs build Nav2'"'"'s NavigateToPose interface into $(VENV) (action tests)'
	@echo 'make bench     run bench/bench_*.py and bench/soak.py (the helpers are modules)'
	@echo 'make policies  regenerate the shipped policies'
	@echo 'make params    regenerate the per-node params files from the parameter dataclasses'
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

demo: install
	$(BIN)/mission

lint: venv
	$(BIN)/ruff check .

# Nav2's NavigateToPose interface from tools/nav2_msgs, built once (cached by its stamp); the
# action-path tests skip where it cannot be built (no cmake or g++).
NAV2_MSGS_STAMP := $(VENV)/.nav2_msgs.stamp
NAV2_MSGS_BUILD := build/nav2_msgs

nav2-msgs: $(NAV2_MSGS_STAMP)

$(NAV2_MSGS_STAMP): $(VENV_STAMP) requirements-nav2.txt $(wildcard tools/nav2_msgs/* tools/nav2_msgs/action/*)
	$(BIN)/pip install -r requirements-nav2.txt
	rm -rf $(NAV2_MSGS_BUILD)
	cmake -S tools/nav2_msgs -B $(NAV2_MSGS_BUILD) -DCMAKE_PREFIX_PATH=$(VENV_ABS) \
		-DPython3_EXECUTABLE=$(BIN)/python -DCMAKE_INSTALL_PREFIX=$(VENV_ABS) -DBUILD_TESTING=OFF
	$(MAKE) -C $(NAV2_MSGS_BUILD) -j2 install
	touch $@

test: install
	-$(MAKE) nav2-msgs
	$(BIN)/ruff check .
	$(BIN)/pytest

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

clean:
	rm -rf build install log $(INSTALL_STAMP) \
		$(addsuffix /build,$(addprefix src/,$(PACKAGES))) src/*/*.egg-info
