# watermaze-mj: `make run` (the main job) and `make test` (the whole suite) each set up .venv first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
OUT ?= out
BASE := $(VENV)/.installed-base
FULL := $(VENV)/.installed-full
PY_ENV := env -u PYTHONDONTWRITEBYTECODE
EXTRAS := '.[dev,bench,ray,rl]'

.PHONY: run test test-fast bench bench-all setup system-deps clean

# `make run` needs the package alone; `make test` and `make bench` add the dev, bench, ray and rl extras
# (rl: Stable-Baselines3 and torch, for the deep-RL baselines). Each is one install (one resolution, one
# build of the editable package); the full install holds the base, so it marks both done.
#
# The venv is made without pip (ensurepip takes ~4 s) and this interpreter's pip puts uv and pip into it
# (`pip --python`, pip >= 22.3; ~2 s); where that fails, a venv with pip, and pip installs, as it does
# where uv fails to. uv downloads and unpacks the wheels in parallel and links them from its cache: the
# full install 11 s where pip takes 40 s, the same packages at the same versions. uv reads no pip
# settings: it is given pip's find-links (PIP_FIND_LINKS and `pip config`), where a machine keeps wheels
# on disk (the CPU build of torch that the rl extra pins, on the development machine). Neither compiles
# bytecode (pip is told --no-compile: torch alone holds thousands of modules): Python compiles and caches
# each module on its first import; `make run` and `make test` let it write its caches (PY_ENV:
# PYTHONDONTWRITEBYTECODE unset, where a machine sets it), else every process would compile what it
# imports, and tests/conftest.py compiles what the tests import once before the workers start.
define venv
	test -x $(PY) || { $(PYTHON) -m venv --without-pip $(VENV) && $(PYTHON) -m pip --python $(PY) install --quiet uv pip; } \
	  || { rm -rf $(VENV) && $(PYTHON) -m venv $(VENV); }
endef

define install
	if test -x $(VENV)/bin/uv; then \
	  links=""; for l in $$PIP_FIND_LINKS $$($(PY) -m pip config get global.find-links 2>/dev/null); do \
	    links="$$links --find-links $$l"; done; \
	  $(VENV)/bin/uv pip install --quiet --python $(PY) $$links $(1) \
	    || { echo "uv could not install; pip installs instead"; $(PY) -m pip install --quiet --no-compile $(1); }; \
	else $(PY) -m pip install --quiet --no-compile $(1); fi
endef

$(BASE): pyproject.toml
	@$(MAKE) --no-print-directory system-deps
	$(venv)
	$(call install,-e .)
	touch $(BASE)

$(FULL): pyproject.toml
	@$(MAKE) --no-print-directory system-deps
	$(venv)
	$(call install,-e $(EXTRAS))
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
	$(PY_ENV) $(VENV)/bin/watermaze reproduce --scale quick --out $(OUT)

# `make test`: every test, on two xdist workers (tests/conftest.py compiles the numba kernels before they
# start); `make test-fast`: the edit loop, without the tests marked slow (pyproject.toml). With the
# caches written, pytest also rewrites each test module once, not once per worker and run (collection
# 9.1 s -> 4.5 s a process).
test: $(FULL)
	$(PY_ENV) $(PY) -m pytest -n 2 --dist loadgroup tests

test-fast: $(FULL)
	$(PY_ENV) $(PY) -m pytest -n 2 --dist loadgroup -m "not slow" tests

# `make bench`: the table of every stage beside its limit (docs/benchmarks.md), then whole runs beside their
# floor (benchmarks/bench_floor.py: quick, paper fast with 5 and 20 seeds, the sensitivity study; about half
# an hour on two cores); `make bench-all`: every benchmark.
bench: $(FULL)
	$(PY_ENV) $(PY) benchmarks/bench_table.py
	$(PY_ENV) $(PY) benchmarks/bench_floor.py --out docs/benchmarks.md

bench-all: $(FULL)
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY_ENV) $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
