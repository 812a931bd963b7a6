# The README's two commands. Both create .venv when it is missing.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint venv native clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[dev,dask]'
	touch $(STAMP)

venv: $(STAMP)

# The C++ closed loop on Pinocchio's compiled rnea/aba (mmpc/native): ~25 s once, cached by a key of its
# source, the pin version and the compiler. Without a compiler mmpc runs its Python loop.
native: $(STAMP)
	@$(BIN)/python -m mmpc.native.build || echo "make: native kernel not built; mmpc runs its Python loop"

demo: native
	$(BIN)/python -m mmpc.app.demo

lint: $(STAMP)
	$(BIN)/ruff check mmpc tests bench
	$(BIN)/ruff format --check mmpc tests bench
	$(BIN)/mypy

test: native
	$(BIN)/ruff check mmpc tests bench
	$(BIN)/ruff format --check mmpc tests bench
	$(BIN)/mypy
	@bash tools/ensure_chromium.sh || echo "make test: chromium unavailable, the browser test will be skipped"
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache mmpc/native/_build
