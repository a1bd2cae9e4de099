# LSys Studio: set-up, test and housekeeping. The README's two commands are `make demo` and `make test`.
PY ?= python3
VENV ?= .venv
PYTEST_ARGS ?=
BIN := $(VENV)/bin
LINT_PATHS := $(wildcard lsys_studio ui tests benchmarks)

# Stamp files: the venv is (re)installed only when pyproject.toml is newer than the last install.
STAMP_RUN := $(VENV)/.installed-run
STAMP_TEST := $(VENV)/.installed-test

.PHONY: demo test quick lint bench clean distclean system-deps rtmidi-jack

## demo: create the venv, install the project, render the showcase sonata (GUI if a display exists)
demo: $(STAMP_RUN)
	$(BIN)/lsys-studio demo

## test: system packages (as root), venv with test extras, lint, then the whole pytest suite in two parts:
## every test but the real-time ones on all cores (pytest-xdist), then the real-time ones alone (marker `realtime`)
JOBS ?= $(shell n=$$(nproc 2>/dev/null || echo 2); [ $$n -gt 4 ] && n=4; echo $$n)
test: system-deps $(STAMP_TEST) lint
	@$(BIN)/python -m pytest -n $(JOBS) --dist loadfile -m "not realtime" $(PYTEST_ARGS); rc1=$$?; \
	echo "make test: the real-time tests, alone"; \
	$(BIN)/python -m pytest -m realtime $(PYTEST_ARGS); rc2=$$?; \
	if [ $$rc1 -eq 5 ] && [ $$rc2 -eq 5 ]; then echo "make test: FAILED: pytest collected no tests (exit 5)" >&2; exit 5; fi; \
	for rc in $$rc1 $$rc2; do if [ $$rc -ne 0 ] && [ $$rc -ne 5 ]; then echo "make test: FAILED (exit $$rc1, then $$rc2)" >&2; exit $$rc; fi; done

## quick: the fast loop for developers: every test but the GUI, the real-time JACK and the external-tool ones (a few minutes)
QUICK_IGNORE := --ignore=tests/ui --ignore=tests/infra --ignore=tests/playback/test_conductor_jack.py \
	--ignore=tests/midi/test_jack_live.py --ignore=tests/cli/test_play_cli.py \
	--ignore=tests/playback/test_conductor_frames.py --ignore=tests/playback/test_conductor_link.py
quick: $(STAMP_TEST)
	$(BIN)/ruff check $(LINT_PATHS)
	$(BIN)/python -m pytest -q -n $(JOBS) -m "not realtime" $(QUICK_IGNORE) $(PYTEST_ARGS)

## lint: ruff, the architecture contracts (layers, no GUI in the engine, no cycles), mypy (strict on the public faces)
lint: $(STAMP_TEST)
	$(BIN)/ruff check $(LINT_PATHS)
	$(BIN)/lint-imports
	$(BIN)/mypy

## bench: run every benchmarks/*.py
bench: $(STAMP_RUN)
	@set -e; files="$(wildcard benchmarks/*.py)"; \
	if [ -z "$$files" ]; then echo "make bench: no benchmarks/*.py yet"; exit 0; fi; \
	for f in $$files; do echo "== $$f"; $(BIN)/python "$$f"; done

## clean: caches, build output and artifacts/ (keeps the venv; `make distclean` removes it too)
clean:
	rm -rf artifacts build dist .pytest_cache .ruff_cache .mypy_cache .hypothesis *.egg-info
	find . -path ./$(VENV) -prune -o -type d -name __pycache__ -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)

# System packages come only from scripts/install-system-deps.sh (fast no-op when all are installed).
system-deps:
	@if [ "$$(id -u)" -eq 0 ]; then scripts/install-system-deps.sh; \
	else echo "make: not root, not installing system packages (see scripts/install-system-deps.sh)"; fi

$(BIN)/python:
	$(PY) -m venv $(VENV) || { echo "make: '$(PY) -m venv' failed; on Debian: apt-get install python3-venv" >&2; exit 1; }

$(STAMP_RUN): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e .
	touch $@

$(STAMP_TEST): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[test]'
	$(MAKE) --no-print-directory rtmidi-jack
	touch $@ $(STAMP_RUN)

# The tests exchange MIDI through JACK (no ALSA sequencer on headless machines). python-rtmidi's PyPI wheels
# for Linux x86_64 are built with JACK (loaded at run time from libjack, which jackd2 brings). Where a wheel
# lacks it (another platform, a source-only release), rebuild it from source against libjack-jackd2-dev.
RTMIDI_HAS_JACK := $(BIN)/python -c 'import rtmidi, sys; sys.exit(rtmidi.API_UNIX_JACK not in rtmidi.get_compiled_api())'
rtmidi-jack:
	@if $(RTMIDI_HAS_JACK); then echo "python-rtmidi: JACK API present"; else \
	  echo "python-rtmidi: wheel lacks the JACK API; building it from source against libjack"; \
	  if [ "$$(id -u)" -eq 0 ]; then scripts/install-system-deps.sh --rtmidi-build; fi; \
	  $(BIN)/python -m pip install --force-reinstall --no-deps --no-binary python-rtmidi python-rtmidi && \
	  $(RTMIDI_HAS_JACK) || { echo "python-rtmidi still has no JACK API" >&2; exit 1; }; fi
