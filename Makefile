# Everything needs only python3 on the machine: the first target run makes the venv.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: setup bytecode demo test lint docs bench soak config-tables clean

$(STAMP): pyproject.toml
	@$(PY) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || { \
	  echo "overtake-cosim needs Python 3.11 or newer; $(PY) is $$($(PY) --version 2>&1)." \
	       "Name a newer one: make $(MAKECMDGOALS) PY=python3.12" >&2; exit 2; }
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,docs,lint]'
	touch $(STAMP)

setup: $(STAMP) bytecode

## bytecode: compile the packages' .pyc files, as pip does for a regular install (an editable
## install does not, and with PYTHONDONTWRITEBYTECODE set every command would recompile ~70
## modules at start-up, ~0.1 s); files already up to date are skipped
bytecode: $(STAMP)
	$(BIN)/python -m compileall -q cosim ego sumo_net

## demo: the main job end to end on a bundled scenario (report §5.2), with plots
demo: $(STAMP) bytecode
	$(BIN)/cosim run scenarios/seed_multiple_reoptimisation.yaml --out runs/demo --plot --force

## test: the whole test suite
test: $(STAMP) bytecode
	$(BIN)/python -m pytest -q

## lint: ruff (style, pyflakes, bugbear, imports) and mypy over the packages (pyproject.toml)
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

## docs: the documentation site (docs/ and the API reference from the docstrings) into site/;
## strict: any warning, a broken link or anchor included, fails the build
## (NO_MKDOCS_2_WARNING: the theme's banner about MkDocs 2, see pyproject.toml)
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

## config-tables: the configuration tables of docs/ from the dataclasses (tests/docs/test_config_docs.py checks them)
config-tables: $(STAMP)
	COSIM_WRITE_DOCS=1 $(BIN)/python -m pytest -q tests/docs/test_config_docs.py

## bench: every benchmark; rewrites bench/RESULTS.md
bench: $(STAMP) bytecode
	$(BIN)/python bench/run_all.py

## soak: the long robustness checks: 300 random scenarios, peak memory of 4 and 40 min runs, a 1 h run, 1000 runs in one process
soak: $(STAMP)
	COSIM_HYPOTHESIS_EXAMPLES=300 $(BIN)/python -m pytest -q tests/cosim/test_properties.py
	$(BIN)/python bench/bench_soak.py --hours 1 --runs 1000

clean:
	rm -rf $(VENV) runs site .pytest_cache
