# cowsim — two commands: `make run` (set up + baseline scenario) and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip --disable-pip-version-check -q
PKGS := cow_interfaces cow_network cow_cam cow_heart cow_inversion cow_bag cow_coordinator cow_studies cowsim
STAMP := $(VENV)/.cowsim-installed
SETUPS := $(foreach p,$(PKGS),src/$(p)/setup.py src/$(p)/package.xml)
SETUPCFGS := $(foreach p,$(PKGS),src/$(p)/setup.cfg)
JOBS ?= 2

.PHONY: run test test-fast bench reproduce lock relock clean venv bytecode kernels

$(PY):
	$(PYTHON) -m venv $(VENV)

# the lock is installed by uv (pinned here; 13 s from an empty cache against pip's 60 s, most
# of them one core resolving and unpacking), the packages of src/ by pip: their setup.cfg put
# their executables in <prefix>/lib/<package>/, where `ros2 run` looks for them (ROS 2's
# ament_python convention; uv's editable installs have no such step), and the `cow` command is
# linked into bin/. Neither writes bytecode (PYTHONDONTWRITEBYTECODE may be set, as here, and
# then every process would compile its imports again): compileall writes it while pip installs
# the packages and the numba kernels compile from src/ (their cache is in src/, where the
# editable install points; the kernels target then finds them cached), all three at once on
# the two cores; a file compileall cannot compile (pip skips those too) is left to the
# interpreter
UV_VERSION := 0.13.8
SRCPATH := $(subst $(eval) ,:,$(addprefix src/,$(PKGS)))
PURELIB = "$$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
$(STAMP): requirements.lock $(SETUPS) $(SETUPCFGS) | $(PY)
	$(PIP) install --no-compile uv==$(UV_VERSION)
	$(VENV)/bin/uv pip install --quiet --python $(PY) -r requirements.lock
	{ nice -n 19 $(PY) -m compileall -q -j 0 $(PURELIB) > /dev/null || true; } & \
	PYTHONPATH=$(SRCPATH) $(PY) -m cow_coordinator.warm & warm=$$!; \
	$(PIP) install --no-deps --no-build-isolation $(addprefix -e src/,$(PKGS)) \
	  && ln -sf ../lib/cow_coordinator/cow $(VENV)/bin/cow; \
	  status=$$?; wait $$warm || status=1; wait; exit $$status
	touch $@

venv: $(STAMP)

# the packages are installed editable, so pip compiles no bytecode for them; every node process
# would otherwise compile its modules again at start (more so where PYTHONDONTWRITEBYTECODE is
# set); compileall skips up-to-date files
bytecode: $(STAMP)
	$(PY) -m compileall -q -j 0 src

# numba compiles the kernels into its cache on first use; on a fresh clone every test and node
# process that starts before the cache exists would compile them again (~35 s of CPU each):
# compile them once first (a second when the cache is current)
kernels: $(STAMP) bytecode
	$(PY) -m cow_coordinator.warm

run: $(STAMP) bytecode
	$(VENV)/bin/cow run baseline --out ros2_ws/runs/baseline

# the suite's parallelism is its JOBS workers, one per core: each test and the processes it
# starts keep to one thread of numba and OpenBLAS (a parallel 1D kernel's OpenMP threads spin
# while they wait, and on two busy cores two of them took ~10 % more CPU than one thread each;
# the 1D kernel's numbers do not depend on its thread count, src/cow_network/test/test_oned.py)
TEST_ENV := NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1

test: $(STAMP) bytecode kernels
	$(TEST_ENV) $(PY) -m pytest -n $(JOBS) --dist loadgroup

test-fast: $(STAMP) bytecode kernels
	$(TEST_ENV) $(PY) -m pytest -n $(JOBS) --dist loadgroup -m "not slow"

bench: $(STAMP) bytecode
	$(VENV)/bin/cow bench --out benchmarks/results

reproduce: $(STAMP) bytecode
	$(VENV)/bin/cow reproduce --out ros2_ws/runs/reproduce

# regenerate requirements.lock from requirements.in in a scratch venv (needs the registry);
# `make lock` keeps every version already pinned (a new dependency moves nothing else),
# `make relock` takes the newest of everything
lock:
	rm -rf /tmp/cowsim-lock && $(PYTHON) -m venv /tmp/cowsim-lock
	/tmp/cowsim-lock/bin/pip install -q -r requirements.in -c requirements.lock
	/tmp/cowsim-lock/bin/python tools/freeze_lock.py > requirements.lock.new
	mv requirements.lock.new requirements.lock

relock:
	rm -rf /tmp/cowsim-lock && $(PYTHON) -m venv /tmp/cowsim-lock
	/tmp/cowsim-lock/bin/pip install -q -r requirements.in
	/tmp/cowsim-lock/bin/python tools/freeze_lock.py > requirements.lock.new
	mv requirements.lock.new requirements.lock

clean:
	rm -rf $(VENV)
