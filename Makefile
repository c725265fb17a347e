# `make test` and `make demo` do all their own set-up on a fresh machine.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: test demo lint bench system-deps urdf clean

$(STAMP): pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,dask]"
	touch $(STAMP)

# check_urdf and a headless browser for the viewer tests; tests skip with a
# message where these cannot be installed (not root, no apt).
system-deps:
	@bash .ci/system-deps.sh

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# Every test, on every core (pytest-xdist): each worker takes an even share in collection
# order, so a module's tests mostly stay together, and an idle worker takes over the tail
# of a busy one's share.
test: $(STAMP) system-deps lint
	$(PY) -m pytest -q -n auto --dist worksteal

demo: $(STAMP)
	$(PY) -m hexapod demo --out demo-output

bench: $(STAMP)
	$(PY) -m benchmarks

urdf: $(STAMP)
	$(PY) -m hexapod urdf --out urdf/hexapod.urdf

clean:
	rm -rf $(VENV) build *.egg-info demo-output
