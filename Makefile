# Every target creates the virtual environment on first use, so a fresh clone needs only
# Python 3.11, gcc and make.
PY      ?= python3.11
VENV    := .venv
PYTHON  := $(VENV)/bin/python
STAMP   := $(VENV)/.installed

# User values (NAME, FORCE) never reach a shell as text: `quoted` gives the variable's raw
# value (not expanded by make, so `$(shell ...)` stays text) inside single quotes, and they
# are not exported (make would expand them for the environment). Every command takes them after
# `--`, so a NAME such as --force is a name, never an option.
unexport NAME FORCE STRICT BROWSER PLATFORMS
quoted = '$(subst ','\'',$(value $(1)))'
name_arg = $(if $(value NAME),$(call quoted,NAME))
# PLATFORMS=linux64 (comma-separated; default all): the operating systems FMUs carry binaries for
platform_arg = $(if $(value PLATFORMS),--platforms $(call quoted,PLATFORMS))

.PHONY: venv test test-slow fmus design scenario scenarios regress bless sweeps bench clean report browser robots identify tuning crosscheck tbb

venv: $(STAMP)

# First use: say what is installed and roughly how long it takes, then let pip print each
# package as it goes (a silent pip looks like a hung command for minutes).
$(STAMP): requirements.lock requirements-nodeps.lock pyproject.toml
	@echo "First use: installing the pinned libraries of requirements.lock into $(VENV)/"
	@echo "  ($$(grep -c '==' requirements.lock) packages: casadi, numpy, scipy, fmpy, matplotlib, dask, pinocchio, ..."
	@echo "   about 1.5 GB; about 4 minutes on a 2-core machine with an empty pip cache)"
	@echo "[1/4] virtual environment $(VENV)/"
	$(PY) -m venv $(VENV)
	@echo "[2/4] pip 23.2.1"
	$(PYTHON) -m pip install --progress-bar on --upgrade pip==23.2.1
	@echo "[3/4] the pinned libraries (pip prints each one)"
	$(PYTHON) -m pip install --progress-bar on -r requirements.lock
	$(PYTHON) -m pip install --progress-bar on --no-deps -r requirements-nodeps.lock
	@echo "[4/4] cosim itself, editable: the \`cosim\` command and \`import cosim\` from any folder"
	$(PYTHON) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $@
	@echo "installed; later runs skip this step"

# BROWSER=0 skips the browser test (it then says so in pytest's summary) and installs nothing.
# Two pytest workers (pytest-xdist), each taking whole test files: the suite is about twice as
# fast on 2 cores; tests that share a file share a worker (their module fixtures, their files).
test: $(STAMP) browser robots tbb
	COSIM_BROWSER=$(if $(filter 0,$(value BROWSER)),0,1) $(PYTHON) -m pytest -q -n 2 --dist loadfile

# The browser test (tests/test_report.py) renders a report in Debian's chromium, headless:
# installed here when missing (as root, from Debian's archive), after saying so; where it
# cannot be, the test skips and says why. BROWSER=0: nothing is installed, the test skips.
browser:
	@if [ "$(filter 0,$(value BROWSER))" = 0 ]; then \
	  echo "BROWSER=0: chromium is not installed and the browser test skips"; exit 0; fi; \
	command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	{ echo "make test renders the report in a real browser: chromium is missing, so it is"; \
	  echo "installed now with apt-get (as root, from Debian's archive; a few hundred MB, a"; \
	  echo "minute or two). Run 'make test BROWSER=0' to skip the browser test instead."; \
	  { DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null 2>&1 || \
	    { apt-get update -q >/dev/null 2>&1 && \
	      DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null; }; } || \
	  echo "chromium could not be installed (needs root and Debian's archive): the browser test will skip"; }

test-slow: $(STAMP)
	$(PYTHON) -m pytest -q -m slow

clean:
	rm -rf fmus results build report

# FMUs (issue 3): every plant and designed controller into fmus/; a model whose generated
# content (hash = GUID) is unchanged is not recompiled. FMI=3: the FMI 3.0 twins, fmus/fmi3/.
# Binaries for linux64 (gcc), win64, darwin64 and darwin-aarch64 (zig, from pip's ziglang);
# PLATFORMS=linux64 builds only those (about 4x faster).
# A damaged fmus/*.fmu (cut short, a CRC error, its binary missing or without its GUID) is
# rebuilt with a warning: the build checks an FMU before it reuses it (cosim.fmi.integrity).
FMI ?= 2
fmus: $(STAMP)
	$(PYTHON) -m cosim fmu $(platform_arg) --fmi $(FMI)

# Controller designs (issue 4): recompute every design into controllers/designs/*.yaml
# (deterministic: fixed seeds; rerunning gives identical files).
design: $(STAMP)
	$(PYTHON) -m cosim design --all

# Scenarios (issue 5): `make scenario NAME=lqi_120deg` builds the FMUs that scenario needs
# that are missing or out of date, runs it and writes results/<NAME>/ (CSV, JSON, PNG); the exit
# code is 0 when every expectation holds or fails as its known_disagreement documents
# (STRICT=1: those fail too). `make scenarios` runs them all (an FMU that cannot be built makes
# its scenarios INVALID, not the whole target) and lists the verdicts.
# A controller FMU that cannot be built for want of its design file gets its design first.
SCENARIO_FMUS = used="$$($(PYTHON) -m cosim needs --all $(2) -- $(1))" || exit 2; \
	if [ -n "$$used" ]; then $(PYTHON) -m cosim fmu $(platform_arg) $$used || exit 1; fi; \
	missing="$$($(PYTHON) -m cosim needs $(2) -- $(1))"; \
	if [ -n "$$missing" ]; then $(PYTHON) -m cosim design $$missing && \
	  $(PYTHON) -m cosim fmu $(platform_arg) $$missing || exit 1; fi

scenario: $(STAMP)
	@test -n $(call quoted,NAME) || { echo "usage: make scenario NAME=<scenario> (see: $(PYTHON) -m cosim list)"; exit 2; }
	@$(call SCENARIO_FMUS,$(call quoted,NAME))
	$(PYTHON) -m cosim run $(if $(value STRICT),--strict) -- $(call quoted,NAME)

scenarios: $(STAMP)
	-@$(call SCENARIO_FMUS,scenarios/*.yaml,--keep-going)
	$(PYTHON) -m cosim run -q scenarios/*.yaml

# The reproduction report (issue 11): builds stale FMUs, runs the scenarios whose results are
# out of date (by content: scenario bytes, tables, FMU GUIDs and bytes), draws the papers'
# figures (scenarios/figures/*.yaml) and writes report/index.html and report/claims.md.
# Each claim's coupling margin (cosim/margin.py) is computed when missing or stale (by the
# same content key; one worker process per core) and shown beside it.
report: $(STAMP)
	-@$(call SCENARIO_FMUS,scenarios/*.yaml,--keep-going)
	$(PYTHON) -m cosim sweep dip_phi0_range -q
	@# seed 002's Figs. 4-7 are drawn from the identification's fit (5 s; once)
	@test -f results/identify/seed002_friction/fit_coaxial_friction_wheel.csv || $(MAKE) --no-print-directory identify
	$(PYTHON) -m cosim report

# Same verdicts in other engines (issue 25): every scenario an SSP can carry, in its
# co-simulation form (Jacobi), exported and run in Ecos, libcosim and fmpy; each engine's signals
# are compared with our master's and the scenario's claims judged again on them:
# results/crosscheck/crosscheck.json, shown by `make report` (report/compatibility.html).
crosscheck: $(STAMP) tbb
	-@$(call SCENARIO_FMUS,scenarios/*.yaml,--keep-going)
	$(PYTHON) -m cosim crosscheck

# Ecos's native library (pip ecospy) needs the system's libtbb12: installed here when missing
# (as root, from Debian's archive), after saying so; where it cannot be, Ecos is shown refused
# (and tests/test_crosscheck.py, which `make test` runs after this, fails naming the reason).
tbb:
	@ldconfig -p 2>/dev/null | grep -q 'libtbb\.so\.12' || \
	{ echo "make crosscheck runs Ecos, whose library needs libtbb12: it is missing, so it is"; \
	  echo "installed now with apt-get (as root, from Debian's archive; a few MB)."; \
	  { DEBIAN_FRONTEND=noninteractive apt-get install -y -q libtbb12 >/dev/null 2>&1 || \
	    { apt-get update -q >/dev/null 2>&1 && \
	      DEBIAN_FRONTEND=noninteractive apt-get install -y -q libtbb12 >/dev/null; }; } || \
	  echo "libtbb12 could not be installed (needs root and Debian's archive): Ecos will be shown refused"; }

# Sweeps (issue 9): the committed examples in scenarios/sweeps/ on an embedded Dask cluster
# (one worker per core); results/sweeps/<sweep>/ holds the table (CSV, Parquet) and the picture.
# A rerun reuses every finished point (Ctrl-C keeps them too).
sweeps: $(STAMP)
	@$(call SCENARIO_FMUS,dip_lqr_ic1 dip_anfis_ic1 dip_anfis_paper_ic1 dip_anfis_tuned_ic1)
	$(PYTHON) -m cosim sweep dip_payload_range
	$(PYTHON) -m cosim sweep dip_working_range
	$(PYTHON) -m cosim sweep dip_phi0_range
	@# the README's copies are what this draws (tests/test_readme_new_user.py checks them)
	cp results/sweeps/dip_payload_range/dip_payload_range.png docs/img/dip_payload_range.png
	cp results/sweeps/dip_working_range/dip_working_range.png docs/img/dip_working_range.png

# Seed 002's friction identification (eqs. 14-17) on SYNTHETIC data (the paper's values plus
# seeded 0.2 deg noise; its measured curves are not digitised): results/identify/seed002_friction/
IDENT := $(foreach e,body1 body2 body3 wheel,scenarios/identify/coaxial_friction_$(e).yaml)
identify: $(STAMP)
	$(PYTHON) -m cosim.fmi coaxial_friction
	$(PYTHON) -m cosim identify $(IDENT) --synthesize results/identify/data/synthetic \
	  --signals plant.theta1,plant.theta2,plant.theta3,plant.phi --noise "0.2 deg" --seed 0
	$(PYTHON) -m cosim identify $(IDENT) --name seed002_friction --sigma "0.2 deg" \
	  $(foreach e,body1 body2 body3 wheel,--data results/identify/data/synthetic_coaxial_friction_$(e).csv) \
	  --fit plant.Cp1=0:0.45:0.0135 --fit plant.Cp2=0:0.04:0.0012 --fit plant.Cp3=0:0.04:0.0012 \
	  --fit plant.Cc=0:4.3:0.129

# Gradient tuning beside the papers' optimisers (issue 27; fits of ours, never claims): seed
# 001's 9 PID gains by L-BFGS-B against the DE, seed 000's ANFIS gains against the GA; about
# 15 s (2026-12-24, 2 shared cores). results/fits/*_gradient_tuning.json, shown by make report.
tuning: $(STAMP)
	$(PYTHON) -m cosim fmu $(platform_arg) trlm trlm_pid dip_payload dip_payload_anfis_tuned
	$(PYTHON) bench/gradient_tuning.py
	$(PYTHON) bench/gradient_tuning.py --seed000

# Benchmarks (not tests): the compiled kernel and instance reuse against the Python path,
# a bare C fmi2DoStep loop and fmpy; lqi_120deg against real time (bench/kernel_speed.py).
bench: $(STAMP) robots
	$(PYTHON) -m cosim fmu $(platform_arg) trlm dip_payload dip_payload_lqr dip_payload_anfis_tuned coaxial_arm coaxial_arm_lqi
	$(PYTHON) -m cosim fmu $(platform_arg) --fmi 3 trlm
	$(PYTHON) bench/contenders.py
	$(PYTHON) bench/kernel_speed.py
	$(PYTHON) bench/master_overheads.py
	$(PYTHON) bench/fmi3_kernel.py
	$(PYTHON) bench/sweep_workers.py
	$(PYTHON) bench/urdf_dynamics.py
	$(PYTHON) bench/urdf_scaling.py
	$(PYTHON) bench/gradient_cost.py

# Regression (issue 6): run every scenario (or NAME=...) and compare with
# scenarios/reference/<name>.csv; `make bless` rewrites references and says what changed.
regress: $(STAMP)
	$(PYTHON) -m cosim fmu $(platform_arg)
	$(PYTHON) -m cosim regress -- $(name_arg)

bless: $(STAMP)
	$(PYTHON) -m cosim fmu $(platform_arg)
	$(PYTHON) -m cosim bless $(if $(filter 1,$(value FORCE)),--force) -- $(name_arg)

# Third-party robot descriptions for the URDF tests and bench (issue 17): example-robot-data
# (double pendulum, UR5, Panda; ~130 MB) installed once into a cache folder outside the venv,
# keyed by version. Where it cannot be installed the tests that need it skip and say why.
ROBOT_DATA_VERSION := 6.0.0
ROBOT_CACHE ?= $(HOME)/.cache/cosim/example-robot-data-$(ROBOT_DATA_VERSION)
export COSIM_ROBOT_DATA := $(ROBOT_CACHE)

robots: $(STAMP)
	@test -f $(ROBOT_CACHE)/.installed || { \
	  echo "once: example-robot-data $(ROBOT_DATA_VERSION) (URDFs and meshes of real robots for the URDF"; \
	  echo "  tests and bench, about 130 MB) into $(ROBOT_CACHE) (ROBOT_CACHE=... elsewhere)"; \
	  $(PYTHON) -m pip install --quiet --no-deps --target $(ROBOT_CACHE) \
	    example-robot-data==$(ROBOT_DATA_VERSION) && touch $(ROBOT_CACHE)/.installed; } || \
	  echo "example-robot-data could not be installed into $(ROBOT_CACHE): the URDF tests against pinocchio will skip"
