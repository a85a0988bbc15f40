# Two commands on a fresh machine: `make study` and `make test`.
# Each creates .venv and installs the pinned dependencies (requirements.lock) and the package when
# needed; the stamp file makes the second call a no-op.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
CORES  ?= 2
CONFIG ?= config/config.yaml

# One numba cache shared by every job, test and benchmark of this checkout.
export NUMBA_CACHE_DIR := $(CURDIR)/.numba_cache
# One thread per run: parallelism comes from running sweep points side by side.
export NUMBA_NUM_THREADS := 1
export OMP_NUM_THREADS := 1

.PHONY: study test bench install clean report

install: $(STAMP)

$(STAMP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q -r requirements.lock
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e .
	touch $(STAMP)

SNAKEMAKE := $(BIN)/snakemake --configfile $(CONFIG) --cores $(CORES)

# --rerun-incomplete: a study killed mid-job leaves that job's outputs marked incomplete; they are
# redone (finished sweep points are reused from results/{scene}/runs). A kill also leaves
# Snakemake's lock behind, so the study unlocks first: do not run two studies in one folder at once.
study: $(STAMP)
	$(SNAKEMAKE) --unlock --quiet all > /dev/null 2>&1 || true
	$(SNAKEMAKE) --rerun-incomplete
	$(MAKE) --no-print-directory report

# The report is rebuilt only when a table or figure is newer than it.
report: reports/report.html

reports/report.html: $(wildcard results/*/metrics.csv reports/*/*.png reports/*/*.md) $(CONFIG)
	$(SNAKEMAKE) --report $@

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m benchmarks

clean:
	rm -rf results/* reports/* .snakemake
