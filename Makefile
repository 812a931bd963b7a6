# The README's two commands. Both create .venv when it is missing.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint venv native docs clean bench-peer

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# The editable install maps every module to its file: adding, moving or removing a module (a pull that turns
# mmpc/x.py into a package mmpc/x/) needs a reinstall. .venv/.modules lists them, rewritten only when it changes.
MODULES := $(VENV)/.modules
$(shell mkdir -p $(VENV) && find mmpc -name '*.py' -not -path '*/_build/*' | LC_ALL=C sort > $(MODULES).new \
	&& (cmp -s $(MODULES).new $(MODULES) || mv $(MODULES).new $(MODULES)); rm -f $(MODULES).new)

# pip install -e builds the native kernel too (scikit-build-core runs CMakeLists.txt, ~30 s): again when its
# sources change.
$(STAMP): $(BIN)/python pyproject.toml CMakeLists.txt $(MODULES) $(wildcard mmpc/native/*.cpp mmpc/native/*.hpp)
	$(BIN)/python -m pip install --quiet -e '.[dev,dask,docs,plan,mujoco,trajopt]'
	touch $(STAMP)

venv: $(STAMP)

# The C++ closed loop on Pinocchio's compiled rnea/aba (mmpc/native): the install above built it; this reports
# it, or builds it at run time (python -m mmpc.native.build, cached by a key of its sources, the pin version and
# the compiler) when the install could not. Without a compiler mmpc runs its Python loop.
native: $(STAMP)
	@$(BIN)/python -m mmpc.native.build || echo "make: native kernel not built; mmpc runs its Python loop"

demo: native
	$(BIN)/python -m mmpc.app.demo

lint: $(STAMP)
	$(BIN)/ruff check mmpc tests bench examples
	$(BIN)/ruff format --check mmpc tests bench examples
	$(BIN)/mypy

# The documentation site from docs/ and the docstrings (mkdocs.yml), warnings as errors. tests/test_docs_site.py
# builds it too, so `make test` fails on a broken page.
docs: $(STAMP)
	$(BIN)/mkdocs build --strict --quiet

# The suite twice: with the kernel, then without it (MMPC_NATIVE=0) on the tests whose code path differs, which
# the first run recorded (-m native: tests/conftest.py).
test: native
	$(BIN)/ruff check mmpc tests bench examples
	$(BIN)/ruff format --check mmpc tests bench examples
	$(BIN)/mypy
	@bash tools/ensure_chromium.sh || echo "make test: chromium unavailable, the browser test will be skipped"
	$(BIN)/python -m pytest -q
	MMPC_NATIVE=0 $(BIN)/python -m pytest -q -m native

clean:
	rm -rf $(VENV) out site build .pytest_cache .ruff_cache mmpc/native/_build

# The trajectory-optimization MPC peer (issue #19, docs/near_limit.md): crocoddyl in a venv of its own, with the
# Pinocchio its wheel was built against (pin 4.0.0; beside mmpc's pin 4.1 its forward dynamics are wrong), driven
# as a subprocess by bench/near_limit.py peer next to fl-cmpc in .venv, in one run.
PEER := .venv-peer
PEER_STAMP := $(PEER)/.installed

$(PEER_STAMP):
	$(PY) -m venv $(PEER)
	$(PEER)/bin/python -m pip install --quiet 'pin==4.0.0' 'crocoddyl==3.2.1' 'mim-solvers==0.3.0'
	touch $(PEER_STAMP)

bench-peer: $(STAMP) $(PEER_STAMP)
	$(BIN)/python bench/near_limit.py peer
