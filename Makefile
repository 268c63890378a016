# cowsim — two commands: `make run` (set up + baseline scenario) and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip --disable-pip-version-check -q
PKGS := cow_interfaces cow_network cow_cam cow_heart cow_inversion cow_bag cow_coordinator
STAMP := $(VENV)/.cowsim-installed
SETUPS := $(foreach p,$(PKGS),src/$(p)/setup.py src/$(p)/package.xml)
JOBS ?= 2

.PHONY: run test test-fast bench reproduce lock clean venv bytecode

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): requirements.lock $(SETUPS) | $(PY)
	$(PIP) install -r requirements.lock
	$(PIP) install --no-deps --no-build-isolation $(addprefix -e src/,$(PKGS))
	touch $@

venv: $(STAMP)

# the packages are installed editable, so pip compiles no bytecode for them; every node process
# would otherwise compile its modules again at start (more so where PYTHONDONTWRITEBYTECODE is
# set); compileall skips up-to-date files
bytecode: $(STAMP)
	$(PY) -m compileall -q src

run: $(STAMP) bytecode
	$(VENV)/bin/cow run baseline --out ros2_ws/runs/baseline

test: $(STAMP) bytecode
	$(PY) -m pytest -n $(JOBS) --dist loadgroup

test-fast: $(STAMP) bytecode
	$(PY) -m pytest -n $(JOBS) --dist loadgroup -m "not slow"

bench: $(STAMP) bytecode
	$(VENV)/bin/cow bench --out benchmarks/results

reproduce: $(STAMP) bytecode
	$(VENV)/bin/cow reproduce --out ros2_ws/runs/reproduce

# regenerate requirements.lock from requirements.in in a scratch venv (needs the registry)
lock:
	rm -rf /tmp/cowsim-lock && $(PYTHON) -m venv /tmp/cowsim-lock
	/tmp/cowsim-lock/bin/pip install -q -r requirements.in
	/tmp/cowsim-lock/bin/python tools/freeze_lock.py > requirements.lock

clean:
	rm -rf $(VENV)
