# asphalt-dem: `make demo` and `make test` work on a fresh machine with python3, make and a C compiler.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test bench contract clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

## demo: bundled sample -> specimen -> ITT, rheology fit and diagnosis; pictures in out/
demo: $(STAMP)
	$(PY) samples/demo.py --out out

## test: the whole test suite, one worker per core (under 10 minutes on 2 cores)
test: $(STAMP)
	$(PY) -m pytest -q -n auto --dist loadfile

## bench: speed tables (not part of test)
bench: $(STAMP)
	$(PY) bench/imaging.py
	$(PY) bench/dem2d.py
	$(PY) bench/dem3d.py
	$(PY) bench/rheology.py

contract: $(STAMP)
	PATH=$(CURDIR)/$(VENV)/bin:$$PATH PYTHON=$(CURDIR)/$(PY) ../shared/tools/contract-check

clean:
	rm -rf out build *.egg-info
