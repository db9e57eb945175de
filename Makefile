# moto_sim_node: bootstrap, test, demo, bench and lint without a ROS installation.
#
#   make demo    run the main job (bootstraps .venv first)
#   make test    run the test suite (bootstraps .venv first)
#   make bench   run every bench/bench_*.py
#   make lint    flake8 + pydocstyle with ament's rules (config in setup.cfg)
#   make clean   remove .venv and build outputs
#
# .venv holds pinned PyPI packages (requirements.txt + constraints.txt), ROS 2 Jazzy's rclpy
# included, plus tf2_msgs, which has no PyPI wheel: tools/build_tf2_msgs.py builds it once from
# vendor/tf2_msgs with the pinned rosidl wheels and the machine's cmake and C/C++ compiler
# (about 20 s; skipped when tf2_msgs already imports, e.g. from a sourced ROS install). The
# repo itself is put on the venv's path by a .pth file, not pip-installed:
# `python -m moto_sim_node.<module>` then always runs the working tree, and colcon (which
# installs through setup.py into its own install/ space) is unaffected.

PYTHON ?= python3
VENV ?= .venv
VENV_PY := $(VENV)/bin/python
STAMP := $(VENV)/.moto-stamp
PYTEST_TIMEOUT ?= 300
# test processes (pytest-xdist); each runs whole test files, on ROS domains of its own
TEST_WORKERS ?= 2
PYTEST_ARGS ?=
DEMO_ARGS ?=
LINT_PATHS := $(wildcard moto_dynamics moto_control moto_sim_node test bench tools launch) setup.py

.PHONY: venv test demo bench lint constraints clean

# The package's bytecode is compiled here (only what changed): every node, test process and
# demo child then loads it instead of compiling the sources again, also where
# PYTHONDONTWRITEBYTECODE=1 keeps Python from writing it (~0.1-0.2 s CPU a process start).
venv: $(STAMP)
	@$(VENV_PY) -c 'import sysconfig, sys; \
	    open(sysconfig.get_paths()["purelib"] + "/moto_sim_node_repo.pth", "w").write(sys.argv[1] + "\n")' \
	    "$(CURDIR)"
	@$(VENV_PY) -m compileall -q -j 0 moto_dynamics moto_control moto_sim_node

# Reinstalls only when the pins change. Installing on top of an existing venv keeps others'
# running processes alive; `make clean venv` gives a from-scratch one.
TF2_MSGS_SOURCES := $(wildcard vendor/tf2_msgs/CMakeLists.txt vendor/tf2_msgs/package.xml \
    vendor/tf2_msgs/msg/*.msg) tools/build_tf2_msgs.py

$(STAMP): requirements.txt constraints.txt $(TF2_MSGS_SOURCES)
	@test -x $(VENV)/bin/pip || $(PYTHON) -m venv --clear $(VENV) || { \
	    echo "make: '$(PYTHON) -m venv' failed; on Debian: apt-get install python3-venv" >&2; \
	    exit 1; }
	$(VENV_PY) -m pip install --quiet --disable-pip-version-check --upgrade \
	    -c constraints.txt pip setuptools
	$(VENV_PY) -m pip install --quiet --disable-pip-version-check \
	    -r requirements.txt -c constraints.txt
	$(VENV_PY) tools/build_tf2_msgs.py
	@touch $@

test: venv
	$(VENV_PY) -m pytest -q test -n $(TEST_WORKERS) --dist loadfile --timeout=$(PYTEST_TIMEOUT) \
	    $(PYTEST_ARGS)

demo: venv
	$(VENV_PY) -m moto_sim_node.demo $(DEMO_ARGS)

bench: venv
	$(VENV_PY) bench/run_all.py

lint: venv
	$(VENV_PY) -m flake8 $(LINT_PATHS)
	$(VENV_PY) -m pydocstyle $(LINT_PATHS)

# Regenerate constraints.txt from a throw-away venv made from requirements.txt alone.
constraints:
	rm -rf .venv-constraints
	$(PYTHON) -m venv .venv-constraints
	.venv-constraints/bin/python -m pip install --quiet --disable-pip-version-check --upgrade pip
	.venv-constraints/bin/python -m pip install --quiet --disable-pip-version-check \
	    -r requirements.txt
	.venv-constraints/bin/python tools/freeze_constraints.py > constraints.txt
	rm -rf .venv-constraints

clean:
	rm -rf $(VENV) .venv-constraints build install log .pytest_cache
	find . -name __pycache__ -type d -not -path './.git/*' -prune -exec rm -rf {} +
