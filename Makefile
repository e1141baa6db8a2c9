# lava-proprio: `make demo` runs the main job, `make test` the test suite.
# Both create .venv from a Python 3.10 found on this machine (lava-nc 0.10.0 and
# lava-dl 0.6.0 on PyPI need 3.10) and install the package with its dev and ray extras.
# The install runs through uv (from PyPI): it downloads and unpacks the ~5 GB of wheels
# (torch's CUDA build) in parallel, several times faster than pip (docs/benchmarks.md,
# "The demo"). `make venv INSTALLER=pip` installs with pip alone, e.g. where packages
# come from an index that only pip's configuration names (uv does not read pip.conf).

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

PACKAGE     := -e '.[dev,ray]'
PIP_INSTALL := $(PY) -m pip install $(PACKAGE)
INSTALLER ?= uv
ifeq ($(INSTALLER),uv)
# If uv cannot install (say, no route to PyPI but through pip's configuration), pip does, and says so.
INSTALL := { $(PY) -m pip install 'uv>=0.5' && $(PY) -m uv pip install --python $(PY) $(PACKAGE); } || \
           { echo "uv could not install; installing with pip instead" >&2; $(PIP_INSTALL); }
else ifeq ($(INSTALLER),pip)
INSTALL := $(PIP_INSTALL)
else
$(error INSTALLER must be uv or pip, got '$(INSTALLER)')
endif

# A Python 3.10 that really runs: python3.10 on PATH (a pyenv shim that has no
# 3.10 selected fails this test), else one installed by pyenv.
PYTHON310 := $(shell \
  for c in python3.10 \
           "$$(command -v pyenv >/dev/null 2>&1 && pyenv root)/versions/"3.10*/bin/python \
           "$$HOME"/.pyenv/versions/3.10*/bin/python; do \
    if [ -n "$$c" ] && "$$c" -c 'import sys; assert sys.version_info[:2] == (3, 10)' >/dev/null 2>&1; then \
      command -v "$$c" 2>/dev/null || echo "$$c"; break; \
    fi; \
  done)

.PHONY: demo test test-slow benchmarks venv clean

demo: $(STAMP)
	$(PY) -m lava_proprio.demo $(DEMO_ARGS)

test: $(STAMP)
	$(PY) -m pytest $(PYTEST_ARGS)

test-slow: $(STAMP)
	$(PY) -m pytest -m slow $(PYTEST_ARGS)

benchmarks: $(STAMP)
	for b in benchmarks/*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

venv: $(STAMP)

$(STAMP): pyproject.toml
	@if [ ! -x "$(PY)" ]; then \
	  if [ -z "$(PYTHON310)" ]; then \
	    echo "error: no Python 3.10 found (lava-nc 0.10.0 and lava-dl 0.6.0 need exactly 3.10)." >&2; \
	    echo "Install one, then run make again, e.g.:" >&2; \
	    echo "  Debian/Ubuntu:  apt-get install python3.10 python3.10-venv" >&2; \
	    echo "  pyenv:          pyenv install 3.10.13" >&2; \
	    echo "  conda:          conda create -n py310 python=3.10 (and put its python3.10 on PATH)" >&2; \
	    exit 1; \
	  fi; \
	  echo "Creating $(VENV) with $(PYTHON310)"; \
	  "$(PYTHON310)" -m venv $(VENV); \
	fi
	$(PY) -m pip install --upgrade pip
	$(INSTALL)
	touch $(STAMP)

clean:
	rm -rf $(VENV) build *.egg-info
