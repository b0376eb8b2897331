# velogym — run `make help` for the targets.
# Everything runs inside a local virtual environment (.venv) that `make`
# creates on first use: the Rust extension is built with maturin in release
# mode, and the Python dependencies come from pyproject.toml's extras.

VENV   ?= .venv
PY     := $(VENV)/bin/python
OUT    ?= out
CARGO  ?= cargo

.DEFAULT_GOAL := help

.PHONY: help
help: ## List the targets
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk 'BEGIN{FS=":.*## "}{printf "  make %-12s %s\n", $$1, $$2}'

$(VENV)/.created:
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip "maturin>=1.8,<2"
	touch $@

# VIRTUAL_ENV names maturin's target: it would otherwise install into
# whatever environment the caller has activated.
.PHONY: develop
develop: $(VENV)/.created ## Build the Rust extension into .venv (release) with the test and sb3 extras
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --quiet --release --extras test,sb3

# The main job needs only the package's own dependencies (no PyTorch).
.PHONY: develop-core
develop-core: $(VENV)/.created ## Build the Rust extension into .venv (release) with the core dependencies only
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --quiet --release

.PHONY: demo
demo: develop-core ## The main job on built-in defaults: thesis reproduction, example ride, power curves, baselines on the suite
	mkdir -p $(OUT)
	$(VENV)/bin/velogym reproduce --out $(OUT)/reproduce
	$(VENV)/bin/velogym simulate examples/hilly_ride.toml --out $(OUT)/hilly_ride.csv --plot $(OUT)/hilly_ride.png
	$(VENV)/bin/velogym power-curve --plot $(OUT)/power_curves.png
	$(VENV)/bin/velogym evaluate --task ride --policy fuzzy-both --compare fuzzy-force pid fuzzy-shift constant --out $(OUT)/evaluate/ride
	$(VENV)/bin/velogym evaluate --task shift --policy agent-shift --compare fuzzy-shift constant --out $(OUT)/evaluate/shift
	$(VENV)/bin/velogym evaluate --task cadence --policy fuzzy-force --compare pid constant --out $(OUT)/evaluate/cadence
	$(VENV)/bin/velogym stress --task ride --policy fuzzy-both --rides 2000 --out $(OUT)/stress

.PHONY: lint
lint: develop ## cargo fmt --check, cargo clippy -D warnings, ruff, stubtest of the .pyi stubs
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --release --all-targets --quiet -- -D warnings
	$(VENV)/bin/ruff check python tests
	$(VENV)/bin/ruff format --check python tests
	$(PY) -m mypy.stubtest velogym._core

.PHONY: test-rust
test-rust: ## Rust unit, integration and property tests
	$(CARGO) test --workspace --release --quiet

.PHONY: test-python
test-python: develop ## Python tests (pytest)
	$(PY) -m pytest -q

.PHONY: test
test: lint test-rust test-python ## Every test: lint, Rust, Python

.PHONY: bench
bench: develop ## Criterion benchmarks of the core
	$(CARGO) bench -p velogym-core

.PHONY: fmt
fmt: $(VENV)/.created ## Format Rust and Python sources
	$(CARGO) fmt --all
	$(VENV)/bin/ruff format python tests
	$(VENV)/bin/ruff check --fix python tests

.PHONY: clean
clean: ## Remove build outputs and the virtual environment
	rm -rf target $(VENV) $(OUT)
