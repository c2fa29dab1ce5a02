# The two commands of the README: `make demo` and `make test`. Each builds .venv
# first where it is missing, from PyPI wheels only (requirements.txt pins them).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.npc_ga-installed
MSG_SOURCES := $(wildcard msg_defs/msg/*.msg) msg_defs/cmake/ros_wheels.cmake msg_defs/CMakeLists.txt msg_defs/package.xml msg_defs/pyproject.toml \
	$(wildcard msg_defs/tf2_msgs/msg/*.msg) msg_defs/tf2_msgs/CMakeLists.txt msg_defs/tf2_msgs/pyproject.toml

.PHONY: venv test demo bench colcon clean

venv: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg $(MSG_SOURCES)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --disable-pip-version-check -q -r requirements.txt
	# The interface package builds against the wheels just installed (no isolation,
	# so that CMake finds them); see docs/packaging.md.
	rm -rf msg_defs/build msg_defs/tf2_msgs/build
	$(BIN)/pip install --disable-pip-version-check -q --no-build-isolation --no-deps --force-reinstall ./msg_defs
	# tf2_msgs (for /tf) has no PyPI wheel: the same TFMessage, built the same way.
	$(BIN)/pip install --disable-pip-version-check -q --no-build-isolation --no-deps --force-reinstall ./msg_defs/tf2_msgs
	$(BIN)/pip install --disable-pip-version-check -q --no-build-isolation --no-deps -e .
	touch $(STAMP)

test: venv
	$(BIN)/python -m pytest -q test

demo: venv
	$(BIN)/npc-ga evolve --config config/demo.yaml --workers 2

bench: venv
	for b in bench/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) msg_defs/build build install log
