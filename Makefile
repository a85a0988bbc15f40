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

.PHONY: study test test-cluster lint bench install clean report docs-figures kernels

install: $(STAMP)

$(STAMP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q -r requirements.lock
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e .
	touch $(STAMP)

SNAKEMAKE := $(BIN)/snakemake --configfile $(CONFIG) --cores $(CORES)

# The guard (pictune.study.guard) holds the folder for one study at a time (a second one refuses),
# removes Snakemake's lock only when no Snakemake runs here (a killed study leaves it), and reruns
# the jobs whose run files changed since they were recorded. --rerun-incomplete: a job killed
# midway is redone; the points it had finished come back from the run cache, not from the solver.
study: $(STAMP)
	$(BIN)/python -m pictune.study.guard --configfile $(CONFIG) --cores $(CORES) --rerun-incomplete
	$(MAKE) --no-print-directory report

# The report is rebuilt only when a table or figure is newer than it.
report: reports/report.html

reports/report.html: $(wildcard results/*/metrics.csv reports/*/*.png reports/*/*.md) $(CONFIG)
	$(SNAKEMAKE) --report $@

# numba compiles a kernel the first time a process calls it unless its cache holds it: this compiles
# the 1-D and the multi-D kernels side by side (`pictune compile`; on a cold cache 80 s and 154 s on a
# slow day of this machine, a second call loads them in a second). A job's planned runtime
# (pictune.study.resources) counts on loading them: compiling in a small batch job made it take
# 205 s against its 3 minutes (the test study's resource test, a cold cache, a slow day). So `make
# test` compiles them first (on a cold cache 9:13 in all against 9:20 without, the same day), and a
# study on a cluster from a fresh checkout wants `make kernels` before it.
kernels: $(STAMP)
	$(BIN)/pictune compile --part multid & multid=$$!; $(BIN)/pictune compile --part 1d && wait $$multid

# The test files run side by side on the machine's cores (pytest-xdist; a file's tests stay in one
# worker, so a module's fixtures are made once): a test suite of mostly one-core work. The files are
# handed out in the order tests/conftest.py gives (--no-loadscope-reorder: xdist would otherwise
# sort them by their number of tests).
test: kernels
	$(BIN)/python -m pytest -q -n $(CORES) --dist loadfile --no-loadscope-reorder

# A real single-node SLURM on this machine (root, Debian's packages), the test study through the
# executor plugin against a local run, then the daemons stopped (tests/cluster/run.sh).
test-cluster: $(STAMP)
	bash tests/cluster/run.sh

# The same checks run inside `make test` (tests/test_lint.py); this target shows them plainly.
# workflow/lint.py runs `snakemake --lint` and fails on any lint but the accepted ones, each with
# its reason there (no conda environment per rule: the software is the pinned .venv), and on a
# workflow that does not load.
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/snakefmt --check Snakefile workflow/rules/*.smk
	$(BIN)/python workflow/lint.py --configfile config/test.yaml

bench: $(STAMP)
	$(BIN)/python -m benchmarks

# The figures in README.md and docs/, written from a study's results, never by hand: Snakemake
# makes (or, when the study has run in this folder, finds up to date) the paper study's Fig. 2 of
# its scene `paper` (the scene's tuned run against its reference at t = 0.35), then it is copied
# to docs/img/. That needs the scene's sweep, bisections and tuning: the whole paper scene of
# config/paper.yaml on a fresh folder. tests/test_docs.py checks that every image under docs/img/
# is written here.
DOCS_CONFIG ?= config/paper.yaml
docs-figures: $(STAMP)
	$(BIN)/snakemake reports/paper/fig2_t035.png --configfile $(DOCS_CONFIG) --cores $(CORES) --rerun-incomplete
	cp reports/paper/fig2_t035.png docs/img/paper_study_fig2.png

clean:
	rm -rf results/* results/.run-cache reports/* .snakemake
