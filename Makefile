# One-command set-up for the visual grasping workspace.
#   make demo    bootstrap, build, run the paper's experiments on the simulator
#   make test    bootstrap, build, lint, type-check and run the whole test suite
#   make build   bootstrap and colcon build
#   make bench   bootstrap, build, run the benchmarks under bench/
#   make clean   remove build/, install/, log/ (make distclean also removes .venv/)
#
# With a ROS 2 Jazzy install sourced (ROS_DISTRO=jazzy) the virtual environment sees the
# system's site-packages and rclpy comes from /opt/ros/jazzy instead of the PyPI wheels.

SHELL := /bin/bash
.SHELLFLAGS := -e -o pipefail -c
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.requirements-installed

# DDS must stay on this machine unless the user says otherwise (tools/env.sh repeats this for
# shells that source it directly).
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

ifeq ($(ROS_DISTRO),jazzy)
  VENV_FLAGS := --system-site-packages
  REQUIREMENTS := requirements.txt
else
  VENV_FLAGS :=
  REQUIREMENTS := requirements.txt requirements-ros.txt
endif

ENV := source tools/env.sh
COLCON_BUILD := env -u PYTHONDONTWRITEBYTECODE colcon build --event-handlers console_cohesion- summary+

.PHONY: help venv build test lint typecheck pytest demo bench clean distclean

help:
	@sed -n '2,7p' Makefile | sed 's/^# \{0,1\}//'

# The stamp is newer than the requirement files once they are installed: a second run
# installs nothing.
$(STAMP): $(REQUIREMENTS)
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV_FLAGS) $(VENV)
	$(VENV)/bin/python -m pip install --quiet $(addprefix -r ,$(REQUIREMENTS))
	@touch $@

venv: $(STAMP)

# After the build, the greedy fit's numba kernel is compiled into numba's cache (seconds the
# first time, a fraction of one after), so that no node compiles it on its first start.
build: venv
	@$(ENV) && $(COLCON_BUILD)
	@$(ENV) && python -m grasp_vision_snakes.algorithm.greedy_backend

lint: venv
	@$(ENV) && ruff check .

# mypy on the pure core (the modules listed in mypy.ini; strict options for the shared ones).
typecheck: venv
	@$(ENV) && mypy

pytest: build
	@$(ENV) && python -m pytest $(PYTEST_ARGS)

test: lint typecheck pytest

# DEMO_ARGS: e.g. --scenario slip, --seed 3, --timeout 90 (see grasp_bringup/README.md).
demo: build
	@$(ENV) && install/grasp_bringup/lib/grasp_bringup/demo $(DEMO_ARGS)

# BENCH_ARGS=--quick: a short run (about 1.5 minutes); results in bench/results.json.
# REAL_VIDEO=DIR: also the tracker on real video (a folder in the DAVIS layout).
bench: build
	@$(ENV) && python bench/run_all.py $(BENCH_ARGS) $(if $(REAL_VIDEO),--real-video $(REAL_VIDEO))

clean:
	rm -rf build install log

distclean: clean
	rm -rf $(VENV)
