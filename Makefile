# watermaze-mj: `make run` (the main job) and `make test` (the whole suite) each set up .venv first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
OUT ?= out
BASE := $(VENV)/.installed-base
FULL := $(VENV)/.installed-full

.PHONY: run test test-fast bench bench-all setup system-deps clean

# `make run` needs the package alone; `make test` and `make bench` add the dev, bench, ray and rl extras
# (rl: Stable-Baselines3 and torch, for the deep-RL baselines). Each is one pip call (one resolution, one
# build of the editable package); the full install holds the base, so it marks both done. (Not
# --no-compile: where PYTHONDONTWRITEBYTECODE is set, every process would compile what it imports.)
$(BASE): pyproject.toml
	@$(MAKE) --no-print-directory system-deps
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -e .
	touch $(BASE)

$(FULL): pyproject.toml
	@$(MAKE) --no-print-directory system-deps
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -e '.[dev,bench,ray,rl]'
	touch $(BASE) $(FULL)

setup: $(FULL)

# Debian packages for headless OpenGL (EGL, with OSMesa as the fallback), and Xvfb + python3-tk for the
# Pathfinder agreement test (jsl-pathfinder builds a Tk window when imported); skipped when present or not root.
system-deps:
	@if command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	  missing=""; \
	  for p in libegl1 libegl-mesa0 libgl1 libosmesa6 xvfb python3-tk; do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	  if [ -n "$$missing" ]; then echo "installing:$$missing"; apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; fi; \
	fi

run: $(BASE)
	$(VENV)/bin/watermaze reproduce --scale quick --out $(OUT)

# `make test`: every test, on two xdist workers (tests/conftest.py compiles the numba kernels before they
# start); `make test-fast`: the edit loop, without the tests marked slow (pyproject.toml). Both let Python
# cache what it compiles (PYTHONDONTWRITEBYTECODE unset, where a machine sets it): else each worker and
# each of the ~30 subprocesses of the suite compiles the project again, and pytest rewrites every test
# module again (collection 9.1 s -> 4.5 s a process; docs/speed.md).
TEST_ENV := env -u PYTHONDONTWRITEBYTECODE

test: $(FULL)
	$(TEST_ENV) $(PY) -m pytest -n 2 --dist loadgroup tests

test-fast: $(FULL)
	$(TEST_ENV) $(PY) -m pytest -n 2 --dist loadgroup -m "not slow" tests

# `make bench`: the table of every stage beside its limit (docs/benchmarks.md); `make bench-all`: every benchmark.
bench: $(FULL)
	$(PY) benchmarks/bench_table.py

bench-all: $(FULL)
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
