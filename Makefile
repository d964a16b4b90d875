# TaSPL-ROS: `make demo` runs the main job, `make test` runs the tests; both
# set up first whatever is missing or stale. See README.md.
SHELL := /bin/bash
.DEFAULT_GOAL := help

VENV_OK  := .venv/.setup-ok
BUILD_OK := ros2_ws/install/.build-ok
# What a rebuild of the workspace depends on (Python sources are symlinked by
# --symlink-install, so editing them needs no rebuild; adding a file to a
# package's data folders changes that folder, which is listed too).
WS_INPUTS := $(shell find ros2_ws/src \( -name package.xml -o -name setup.py -o -name setup.cfg \
  -o -name CMakeLists.txt -o -name '*.msg' -o -name '*.srv' \) -not -path '*/build/*') \
  $(shell find ros2_ws/src -mindepth 2 -maxdepth 3 -type d \( -name config -o -name launch \
  -o -name models -o -name data -o -name foxglove \))
RUN := source ./env.sh &&
PYTEST_ARGS ?=

.PHONY: help setup demo test lint bench-setup clean

help:
	@echo "make demo    set up if needed, then run the demo"
	@echo "make test    set up if needed, then run lint and the whole test suite"
	@echo "make setup   create .venv with the pinned requirements and build ros2_ws"
	@echo "make clean   remove .venv and the workspace build"

setup: $(BUILD_OK)

$(VENV_OK): requirements.txt scripts/setup.sh
	@scripts/setup.sh venv

$(BUILD_OK): $(VENV_OK) $(WS_INPUTS) scripts/setup.sh
	@scripts/setup.sh build

demo: setup
	@$(RUN) scripts/demo.sh $(DEMO_ARGS)

lint: setup
	@$(RUN) ruff check . && ruff format --check .

test: setup lint
	@$(RUN) python -m pytest $(PYTEST_ARGS)

bench-setup:
	@scripts/bench_setup.sh

clean:
	rm -rf .venv ros2_ws/build ros2_ws/install ros2_ws/log
