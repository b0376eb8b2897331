# velogym — run `make help` for the targets.
# Everything runs inside a local virtual environment (.venv) that `make`
# creates on first use: the Rust extension is built with maturin in release
# mode, and the Python dependencies come from pyproject.toml's extras.

VENV   ?= .venv
PY     := $(VENV)/bin/python
# A second environment with the newest gymnasium (the main one has Ray's pin,
# gymnasium 1.2.2, the lowest velogym supports) and neither PyTorch nor Ray.
LATEST ?= .venv-latest
WHEELS := target/wheels
# The tests of what velogym does with gymnasium's API: env and vector env
# classes, spaces and checkers, wrappers, registration, array layouts.
LATEST_TESTS := tests/test_envs.py tests/test_tasks_v1.py tests/test_array_layouts.py \
                tests/test_api_hostile.py tests/test_baselines.py
OUT    ?= out
CARGO  ?= cargo
# uv writes the installed packages' bytecode (.pyc) at install time, and
# develop compiles velogym's own (editable) modules. Where
# PYTHONDONTWRITEBYTECODE is set (as on this project's machines and CI), Python
# would otherwise compile torch, Ray, matplotlib, ... from source in every
# process the tests start (importing torch, ray, gymnasium, matplotlib and
# stable_baselines3 took 13-18 s without the .pyc files, 5-7 s with them, on
# the 2-core AVX2 EPYC of 2026-12-24 during a training run).
export UV_COMPILE_BYTECODE := 1

.DEFAULT_GOAL := help

.PHONY: help
help: ## List the targets
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk 'BEGIN{FS=":.*## "}{printf "  make %-12s %s\n", $$1, $$2}'

# uv installs the extras (PyTorch, JAX, Ray: some 7 GB) in a fraction of pip's
# time, in parallel and from its cache; maturin's --uv uses the one in .venv.
$(VENV)/.created:
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet "maturin>=1.8,<2" "uv>=0.9"
	touch $@

# VIRTUAL_ENV names maturin's target: it would otherwise install into
# whatever environment the caller has activated.
.PHONY: develop
develop: $(VENV)/.created ## Build the Rust extension into .venv (release) with the test, train, zoo, sbx, ray and docs extras
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --uv --quiet --release --extras test,train,zoo,sbx,ray,docs
	$(PY) -m compileall -q python

# The main job needs only the package's own dependencies (no PyTorch).
.PHONY: develop-core
develop-core: $(VENV)/.created ## Build the Rust extension into .venv (release) with the core dependencies only
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --uv --quiet --release
	$(PY) -m compileall -q python

.PHONY: demo
demo: develop-core ## The main job on built-in defaults: thesis reproduction, example ride, power curves, baselines and agents on the suite (v1 and v3), stress
	mkdir -p $(OUT)
	$(VENV)/bin/velogym reproduce --out $(OUT)/reproduce
	$(VENV)/bin/velogym simulate examples/hilly_ride.toml --out $(OUT)/hilly_ride.csv --plot $(OUT)/hilly_ride.png
	$(VENV)/bin/velogym power-curve --plot $(OUT)/power_curves.png
	$(VENV)/bin/velogym evaluate --task ride --policy agent-ride --compare fuzzy-both pid-both fuzzy-force pid fuzzy-shift constant --out $(OUT)/evaluate/ride
	$(VENV)/bin/velogym evaluate --task shift --policy agent-shift --compare fuzzy-shift constant --out $(OUT)/evaluate/shift
	$(VENV)/bin/velogym evaluate --task cadence --policy fuzzy-force --compare pid constant --out $(OUT)/evaluate/cadence
	$(VENV)/bin/velogym evaluate --task ride --policy agent-ride-v3 --compare pid-both pid-both-v3 fuzzy-both fuzzy-force pid constant --out $(OUT)/evaluate/ride-v3
	$(VENV)/bin/velogym evaluate --task shift --policy agent-shift-v3 --compare threshold-shift fuzzy-shift constant --out $(OUT)/evaluate/shift-v3
	$(VENV)/bin/velogym stress --task ride --policy fuzzy-both --rides 2000 --out $(OUT)/stress
	$(VENV)/bin/velogym stress --task ride --policy agent-ride-v3 --rides 2000 --compare pid-both-v3 --out $(OUT)/stress-v3

.PHONY: lint
lint: develop ## cargo fmt --check, cargo clippy -D warnings, ruff, stubtest of the .pyi stubs
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --profile test-release --all-targets --quiet -- -D warnings
	$(VENV)/bin/ruff check python tests examples tools docs
	$(VENV)/bin/ruff format --check python tests examples tools docs
	$(PY) -m mypy.stubtest velogym._core

# The test-release profile (Cargo.toml): release optimizations without LTO,
# shared with clippy's build scripts and proc macros. velogym-py has no Rust
# tests (the Python tests cover it); clippy checks it, maturin builds it.
.PHONY: test-rust
test-rust: ## Rust unit, integration and property tests
	$(CARGO) test --workspace --exclude velogym-py --profile test-release --quiet

.PHONY: test-python
test-python: develop ## Python tests (pytest), Ray's on a local runtime, on the lowest supported gymnasium
	$(PY) -c "import gymnasium, ray; print('gymnasium', gymnasium.__version__, '/ ray', ray.__version__)"
	$(PY) -m pytest -q -n 2 --dist loadgroup

$(LATEST)/.created:
	python3 -m venv $(LATEST)
	touch $@

.PHONY: test-latest
test-latest: develop $(LATEST)/.created ## The gymnasium-facing tests on the newest gymnasium, without PyTorch or Ray
	rm -rf $(WHEELS)
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin build --quiet --release -i $(PY) -o $(WHEELS)
	VIRTUAL_ENV=$(abspath $(LATEST)) $(VENV)/bin/uv pip install --quiet --upgrade "$$(ls $(WHEELS)/velogym-*.whl)[test]" gymnasium
	VIRTUAL_ENV=$(abspath $(LATEST)) $(VENV)/bin/uv pip install --quiet --reinstall --no-deps $(WHEELS)/velogym-*.whl
	$(LATEST)/bin/python -c "import gymnasium; print('gymnasium', gymnasium.__version__)"
	$(LATEST)/bin/python -m pytest -q -p no:cacheprovider -n 2 $(LATEST_TESTS)

# The documentation: Sphinx with warnings as errors (-n: every reference,
# internal link and toctree entry must resolve). make test builds it in
# tests/test_docs.py (part of test-python) and runs every code block of the
# README and of docs/ (test-docs, pytest-markdown-docs).
DOCS_BUILD ?= docs/_build

.PHONY: docs
docs: develop ## Build the documentation into docs/_build/html, warnings as errors
	$(VENV)/bin/sphinx-build -E -W --keep-going -n -q -b html docs $(DOCS_BUILD)/html

.PHONY: test-docs
test-docs: develop ## Run every code block of README.md and docs/ as a test
	$(PY) -m pytest -q -p no:cacheprovider --markdown-docs -m markdown-docs README.md docs

.PHONY: test
test: lint test-rust test-python test-latest test-docs ## Every test: lint, Rust, Python (lowest and newest gymnasium), docs

.PHONY: bench
bench: develop ## Criterion benchmarks of the core
	$(CARGO) bench -p velogym-core

.PHONY: fmt
fmt: $(VENV)/.created ## Format Rust and Python sources
	$(CARGO) fmt --all
	$(VENV)/bin/ruff format python tests examples tools docs
	$(VENV)/bin/ruff check --fix python tests examples tools docs

.PHONY: clean
clean: ## Remove build outputs and the virtual environment
	rm -rf target $(VENV) $(LATEST) $(OUT) $(DOCS_BUILD)
