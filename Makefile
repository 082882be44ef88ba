VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: test lint bench paper families venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,dask]'
	touch $(STAMP)

# two test processes (pytest-xdist), a test file per process at a time: its module fixtures are built once
test: $(STAMP)
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg $(PY) -m pytest -q -n 2 --dist loadfile

# ruff as configured in pyproject.toml (pyflakes, pycodestyle, import order, docstring layout)
lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/wsplan bench --suite quick --seeds 2 --budget 1 --grace 3 --out results/quick

# The paper reproduction (about 80 min on 2 cores); --resume continues an interrupted run.
PAPER_PLANNERS := wsplan,wsplan_paper,prm,prmstar,rrt,rrtconnect,prm+max_samples=4000
paper: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/wsplan bench --suite paper --planners $(PAPER_PLANNERS) --seeds 20 --budget 10 --narrow-budget 30 --out results/paper --resume
	MPLBACKEND=Agg $(PY) -m bench.paper results/paper

# The held-out families suite (12 families x 25 instances, seeds >= 1000), one run per instance and
# planner: 1200 runs, about 60 min on 2 cores (a sample of one instance per family, 48 runs, took
# 135 s of runs + 4 s expansion + 18 s report on the shared machine: x25 = 56 min of runs);
# --resume continues an interrupted run.
FAMILY_PLANNERS := wsplan,rrtconnect,prm,rrtstar
families: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/wsplan bench --suite families --planners $(FAMILY_PLANNERS) --seeds 1 --budget 5 --out results/families --resume

clean:
	rm -rf $(VENV) build *.egg-info
