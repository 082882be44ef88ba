VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: test lint bench anytime paper families maps venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,dask,arena]'
	touch $(STAMP)

# two test processes (pytest-xdist), a test file per process at a time: its module fixtures are built once
test: $(STAMP)
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg $(PY) -m pytest -q -n 2 --dist loadfile

# ruff as configured in pyproject.toml (pyflakes, pycodestyle, import order, docstring layout), and
# import-linter's contracts there (the packages' layers, wsplan's stages)
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports

# the quick benchmark: the planners of the paper's comparison and OMPL's classics; the anytime
# planners (aorrtc, sorrtstar, rrtconnect_shortcut, ...) are measured over time by `make anytime`
QUICK_PLANNERS := wsplan,wsplan_paper,prm,prmstar,rrt,rrtconnect,rrtstar,bitstar,fmt,kpiece1,informedrrtstar
bench: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/wsplan bench --suite quick --planners $(QUICK_PLANNERS) --seeds 2 --budget 1 --grace 3 --out results/quick

# Quality over time in open worlds (the paper's open-world claim): wsplan against the anytime planners
# on the first 25 held-out seeds of each random-polygon family and on the paper's random-polygon scenes
# (20 seeds), 2 s each; about 20 min on 2 cores.
ANYTIME_PLANNERS := wsplan,aorrtc,rrtstar,bitstar,rrtconnect_shortcut
anytime: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/wsplan bench --suite families --only 'rp_*' --family-count 25 --planners $(ANYTIME_PLANNERS) --seeds 1 --budget 2 --out results/families/anytime --resume
	MPLBACKEND=Agg $(VENV)/bin/wsplan bench --suite paper --only 'paper_rp_*' --planners $(ANYTIME_PLANNERS) --seeds 20 --budget 2 --out results/paper/anytime --resume

# The paper reproduction (about 80 min on 2 cores); --resume continues an interrupted run.
PAPER_PLANNERS := wsplan,wsplan_paper,prm,prmstar,rrt,rrtconnect,prm+max_samples=4000
paper: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/wsplan bench --suite paper --planners $(PAPER_PLANNERS) --seeds 20 --budget 10 --narrow-budget 30 --out results/paper --resume
	MPLBACKEND=Agg $(PY) -m bench.paper results/paper

# The held-out families suite (12 families x 100 instances, seeds 1000-1099, never used to tune), one
# run per instance and planner: wsplan and RRTConnect on all of them, PRM and RRT* (which run to the
# 5 s budget on most) on each family's first 25 seeds; 2994 runs, 90 min on 2 cores.  --resume keeps
# the runs already in results/families (delete runs.jsonl.gz for a fresh run) and continues an
# interrupted one; the last command writes the report over all of them and archives the runs into
# runs.jsonl.gz (runs.jsonl alone would be over 5 MB in git).
FAMILY_PLANNERS := wsplan,rrtconnect
FAMILY_COSTLY_PLANNERS := prm,rrtstar
FAMILY_COSTLY_COUNT := 25
families: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/wsplan bench --suite families --planners $(FAMILY_PLANNERS) --seeds 1 --budget 5 --out results/families --resume --no-plots
	MPLBACKEND=Agg $(VENV)/bin/wsplan bench --suite families --planners $(FAMILY_COSTLY_PLANNERS) --family-count $(FAMILY_COSTLY_COUNT) --reference prm --seeds 1 --budget 5 --out results/families --resume --no-plots
	MPLBACKEND=Agg $(VENV)/bin/wsplan report results/families --archive-runs

# The bundled real-map suite (scenarios/suites/maps: office, warehouse and maze floor plans imported as
# ROS YAML+PGM or MovingAI .map), wsplan and RRTConnect on each map family's first MAPS_COUNT seeds
# (1000 on), one run per instance and planner, 5 s budget: 300 runs, about 5 min on 2 cores.  --resume
# continues an interrupted run; the last command writes the report over all of them.
MAPS_PLANNERS := wsplan,rrtconnect
MAPS_COUNT := 50
maps: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/wsplan bench --suite maps --planners $(MAPS_PLANNERS) --family-count $(MAPS_COUNT) --seeds 1 --budget 5 --jobs 2 --out results/maps --resume --no-plots
	MPLBACKEND=Agg $(VENV)/bin/wsplan report results/maps

clean:
	rm -rf $(VENV) build *.egg-info
