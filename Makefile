# Two set-up commands (README): `make demo` runs the main job, `make test` runs the tests.
# Both create .venv when missing, install the pinned dependencies and the project's
# ament_python packages, set the ROS environment and run.
PYTHON  ?= python3
VENV    ?= .venv
VPY     := $(VENV)/bin/python
PKGS    := boom_core boom_ros boom_planner_node boom_controller_node proximity_sensor_sim \
           hydraulic_drive_sim boom_teleop boom_tools boom_bringup
SOURCES := $(shell find src config -type f -not -path '*/__pycache__/*' -not -path '*.egg-info*' \
                       -not -path '*/build/*' 2>/dev/null)
export AMENT_PREFIX_PATH := $(abspath $(VENV))
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export RMW_IMPLEMENTATION ?= rmw_fastrtps_cpp
export PYTHONUNBUFFERED := 1
ARGS ?=

.PHONY: demo test bench faults install lint clean
demo: $(VENV)/.installed
	$(VPY) -m boom_tools.demo $(ARGS)

test: $(VENV)/.installed
	$(VPY) -m pytest tests $(ARGS)

bench: $(VENV)/.installed
	$(VPY) benchmarks/run_all.py $(ARGS)

# The fault suite (docs/reliability.md): many minutes of live graphs, not part of `make test`.
faults: $(VENV)/.installed
	$(VPY) -m boom_tools.faults.runner $(ARGS)

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check src tests benchmarks tools docs

install: $(VENV)/.installed

$(VPY):
	$(PYTHON) -m venv $(VENV)

$(VENV)/.deps: requirements.txt | $(VPY)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet -r requirements.txt
	touch $@

# Non-editable installs: `pip install -e` skips data_files and so never registers
# the packages in the ament index.
$(VENV)/.installed: $(VENV)/.deps $(SOURCES) Makefile tools/link_ament_executables.py
	cd src && ../$(VPY) -m pip install --quiet --no-deps --no-build-isolation --force-reinstall $(addprefix ./,$(PKGS))
	rm -rf $(addsuffix /build,$(addprefix src/,$(PKGS))) src/*/*.egg-info
	$(VPY) tools/link_ament_executables.py $(PKGS) > /dev/null
	touch $@

clean:
	rm -rf $(VENV) src/*/build src/*/*.egg-info
