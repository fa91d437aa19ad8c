# Two entry points, each sets up the project-local virtual environment by itself.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test bench clean

run: $(STAMP)           ## run the demo flow on the embedded default data
	$(BIN)/dexter run demo

test: $(STAMP)          ## run the test suite, a test file per core (a file's tests share its fixtures)
	$(BIN)/python -m pytest -n auto --dist loadfile --durations=15

bench: $(STAMP)         ## print the performance figures of DESIGN.md
	$(BIN)/dexter bench

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
	touch $(STAMP)

clean:
	rm -rf $(VENV) .dexter
