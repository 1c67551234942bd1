# dgnav: `make run` (main job, quick profile) and `make test` set themselves up on a bare machine.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PROFILE ?= quick
APT_PACKAGES := libusb-1.0-0 libgl1 libegl1 libgomp1

.PHONY: setup run smoke test lint bench house clean-venv

setup: $(VENV)/.installed

# Idempotent: re-runs only when pyproject.toml changes. torch is pinned in the same command
# as everything else (an unpinned torch pulls a multi-GB CUDA build).
$(VENV)/.installed: pyproject.toml
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing system packages:$$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq $$missing; \
	fi
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q "torch==2.13.0" -e ".[dev]"
	@touch $@

# the results page: docs/results.md from the quick profile, runs/<profile>/results.md otherwise
RESULTS := $(if $(filter quick,$(PROFILE)),docs/results.md,runs/$(PROFILE)/results.md)

run: setup
	$(PY) -m dgnav.cli notebooks --profile $(PROFILE)
	$(PY) -m dgnav.cli results --profile $(PROFILE) --out $(RESULTS)

smoke: setup
	$(PY) -m dgnav.cli notebooks --profile smoke --cell-timeout 600
	DGNAV_PROFILE=smoke $(PY) -m pytest -q -m notebook_outputs tests/test_notebook_outputs.py
	$(PY) -m dgnav.cli results --profile smoke --out runs/smoke/results.md

test: setup
	$(PY) -m pytest -q

lint: setup
	$(VENV)/bin/ruff check src tests benchmarks data_scripts experiments

bench: setup
	$(PY) benchmarks/bench_sim.py
	$(PY) benchmarks/bench_mapping.py
	$(PY) benchmarks/bench_planner.py
	$(PY) benchmarks/bench_text_encoder.py
	$(PY) benchmarks/bench_eval.py --profile quick

house: setup
	$(PY) -m dgnav.cli house --seed 7 --out runs/figures/house_7.png --shade

clean-venv:
	rm -rf $(VENV)
