# Two commands for a fresh machine with Python 3.11: `make demo` and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: demo test lint docs fuzz mutate install browser clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test,paper,rays,dataset,physics]"
	$(BIN)/ellipgrasp warmup
	touch $@

install: $(BIN)/.installed

demo: $(BIN)/.installed
	$(BIN)/ellipgrasp demo

# The viewer test opens a page in headless Chromium: Debian's package, installed here when missing
# and apt-get can (root); otherwise that one test is skipped and says why.
browser:
	@command -v chromium >/dev/null 2>&1 || { command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ] && \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) || \
	  echo "make: chromium not installed (needs apt-get as root); the browser test will be skipped"; }

# Lint (ruff), types (mypy), then the suite (which checks the import layering and builds the API reference).
lint: $(BIN)/.installed
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy

# The suite runs on two pytest-xdist workers (CI has 2 cores; the kernels' own threads fill the gaps).
test: $(BIN)/.installed browser lint
	$(BIN)/python -m pytest -q -n 2

# The API reference from the docstrings (pdoc), the modules listed in docs/api_modules.txt.
docs: $(BIN)/.installed
	$(BIN)/pdoc --docformat numpy -o docs/api $$(cat docs/api_modules.txt)
	@echo "make: wrote docs/api/index.html"


# The long property-test run (over 100,000 examples; about half an hour on 2 cores) and the CLI fuzz
# of malformed grasp files and meshes; both print their counts per outcome.
fuzz: $(BIN)/.installed
	HYPOTHESIS_PROFILE=fuzz $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_properties.py
	$(BIN)/python benchmarks/fuzz_cli.py --examples 2000 --meshes 300 --seed 0

# Mutation testing (mutmut, the `mutate` extra) of the core, the methods, meshes, planning, data sets and
# physics: the kill rate per module and the survivors (hours on 2 cores; results are kept in
# build/mutation, so a second run goes on where the first stopped). Report: docs/mutation.md.
mutate: $(BIN)/.installed
	$(BIN)/python -m pip install -q -e ".[mutate]"
	$(BIN)/python benchmarks/mutate.py $(MUTATE_ARGS)

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache docs/api
