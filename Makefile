# Two commands: `make test` and `make demo`. Each sets up what is missing (stamp files), then runs.
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
STAMPS := $(VENV)/.stamps
WS := ros_ws
PKG_SOURCES := $(shell find $(WS)/src -type f -not -path '*/__pycache__/*' -not -path '*/test/*')
CLI_SOURCES := $(shell find tools/hrm_ros2cli -type f -not -path '*/__pycache__/*' -not -path '*.egg-info*')
KEY_FILE ?= $(HOME)/.config/hrm_ground_test/operator.key
IN_ENV := source ./env.sh &&

.PHONY: help setup test lint demo bench bench-network batch faults clean

help:
	@echo "make test   set up (venv, workspace, key file) if needed, lint, run every test"
	@echo "make demo   set up if needed, run the paper's experiment through the node graph"
	@echo "            (RTF=max: unpaced, as fast as the machine allows; RTF=1 by default)"
	@echo "            (HOSTS=split: on three hosts in network namespaces, root; LOSS=5: 5 % packet loss on each link)"
	@echo "make bench  set up if needed, run the benchmarks and write bench/RESULTS.md"
	@echo "            (all but the network section; make bench-network runs that one, ~27 min)"
	@echo "make faults set up if needed, run the fault, bad-input and security campaign through the"
	@echo "            graph and write bench/FAULTS.md (~12 min here; FAULT_JOBS=2 graphs at once)"
	@echo "make batch  set up if needed, run scenarios through N graphs at once (N=2; SCENARIOS="
	@echo "            'scenarios/*.yaml' by default, TASKS= one per scenario); records in outputs/batch/"

setup: $(STAMPS)/deps $(STAMPS)/ros2cli $(WS)/install/.built $(KEY_FILE) $(STAMPS)/net-tools

$(STAMPS)/deps: requirements.txt constraints.txt
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q --disable-pip-version-check -r requirements.txt -c constraints.txt
	@mkdir -p $(STAMPS) && touch $@

# Our `ros2` subset goes into the venv only when no real ros2 is on PATH outside it (the subset
# of another checkout, from its env.sh, is not a real one).
$(STAMPS)/ros2cli: $(STAMPS)/deps $(CLI_SOURCES)
	@if other="$$(PATH="$$(echo "$$PATH" | tr ':' '\n' | grep -v "$(CURDIR)/$(VENV)/bin" | paste -sd:)" \
	    command -v ros2)" && ! grep -qs hrm_ros2cli "$$other"; then \
	  echo "a real ros2 is on PATH: not installing the hrm_ros2cli subset"; \
	else \
	  $(VENV)/bin/python -m pip install -q --disable-pip-version-check --no-deps -e tools/hrm_ros2cli; \
	fi
	@touch $@

$(WS)/install/.built: $(STAMPS)/deps $(PKG_SOURCES)
	source $(VENV)/bin/activate && cd $(WS) && flock .build.lock \
	  colcon --log-base log build --symlink-install --base-paths src --event-handlers console_cohesion- summary- \
	  > /dev/null
	@touch $@

# The split rig (--hosts split) builds network namespaces with iproute2 and nftables: installed
# from Debian when missing and we are root; without them the split tests say why they skip.
$(STAMPS)/net-tools:
	@if command -v ip >/dev/null && command -v nft >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  apt-get install -y -q iproute2 nftables >/dev/null 2>&1 || \
	  { apt-get update -q >/dev/null && apt-get install -y -q iproute2 nftables >/dev/null; } || \
	  echo "could not install iproute2/nftables: the split-host tests will be skipped"; \
	else echo "iproute2/nftables missing and not root: the split-host tests will be skipped"; fi
	@mkdir -p $(STAMPS) && touch $@

# The viewer's test loads its page in a real headless browser: Debian's chromium and its driver,
# installed when missing and we are root; without them that test says why it skips.
$(STAMPS)/browser:
	@if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  apt-get install -y -q chromium chromium-driver >/dev/null 2>&1 || \
	  { apt-get update -q >/dev/null && apt-get install -y -q chromium chromium-driver >/dev/null; } || \
	  echo "could not install chromium/chromium-driver: the viewer's browser test will be skipped"; \
	else echo "chromium/chromium-driver missing and not root: the viewer's browser test will be skipped"; fi
	@mkdir -p $(STAMPS) && touch $@

$(KEY_FILE):
	@mkdir -p "$(dir $(KEY_FILE))" && chmod 700 "$(dir $(KEY_FILE))"
	@( umask 077 && $(VENV)/bin/python -c "import secrets; print(secrets.token_hex(32))" > "$@" )
	@echo "created operator key $@ (mode 600)"

lint: $(STAMPS)/deps
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# Two workers (each its own ROS_DOMAIN_ID, conftest.py), whole files per worker: lockstep makes
# the graph tests independent of the load the other worker puts on the machine.
test: setup $(STAMPS)/bench-deps $(STAMPS)/browser lint
	$(IN_ENV) python -m pytest -q -n 2 --dist loadfile

RTF ?= 1
HOSTS ?= one
LOSS ?= 0
NETEM ?=
demo: setup
	$(IN_ENV) python -m hrm_bringup.demo --out outputs --real-time-factor $(RTF) --hosts $(HOSTS) --link-loss $(LOSS) --netem "$(NETEM)"

# Benchmark-only peers (pink, NEO's solver stack): their own requirements file, never imported
# by the packages.
$(STAMPS)/bench-deps: $(STAMPS)/deps requirements-bench.txt constraints.txt
	$(VENV)/bin/python -m pip install -q --disable-pip-version-check -r requirements-bench.txt -c constraints.txt
	@touch $@

bench: setup $(STAMPS)/bench-deps
	$(IN_ENV) python bench/run_all.py

# The rig over a network and the batch throughput (~27 min here): its section of RESULTS.md.
bench-network: setup $(STAMPS)/bench-deps
	$(IN_ENV) python bench/run_all.py --only network

# The fault campaign: every row through the real graph (two trials at once), 1e5 fuzz inputs
# per decoder; exits non-zero when a row does not hold.
FAULT_JOBS ?= 2
faults: setup
	$(IN_ENV) python bench/faults.py --jobs $(FAULT_JOBS)

N ?= 2
SCENARIOS ?= $(wildcard scenarios/*.yaml)
TASKS ?= $(words $(SCENARIOS))
batch: setup
	$(IN_ENV) python -m hrm_bringup.batch --jobs $(N) --tasks $(TASKS) --out outputs/batch $(SCENARIOS)

clean:
	rm -rf $(WS)/build $(WS)/install $(WS)/log outputs
