# drifter: build, test, benchmark and regenerate the paper's results. `make` alone prints this.
#
#   make figures        the paper's results: Figs 2-7 and their extras, the summary table with the
#                       means, the spectra, the reproduction report (101 x 101 grids)
#   make test           core library and analysis crate tests (the README's test command)
#   make all            make figures and every study beyond the paper that CI checks byte for byte:
#                       the estimator comparison, identifiability, experiment design, the motion
#                       modes and steering (make control), the bench history
#   make install        an optimised drifter on the PATH (cargo install --path analysis --locked)
#   make figures-quick  make figures at GRID=21 into results/quick/ (for review; not committed)
#   make all-quick      make all at GRID=21 SEEDS=4 into results/quick/ (for review; not committed)
#   make bench          criterion benchmarks
#   make bench-check    instruction counts (valgrind) against benches/history.csv; fails on a rise > 3 %
#   make bench-record   append instruction counts and criterion medians to benches/history.csv
#   make reproduction   the reproduction study (analysis/REPRODUCTION.md; part of make figures)
#   make repro-search   the joint search over every undisclosed choice (10^5 members; not part of
#                       make figures, which reads its committed summary)
#   make repro-search-slurm  the same search's shards on a real single-node Slurm, compared
#                       byte for byte with the local run of make repro-search
#   make repro-search-check  re-runs every 499th member of the search against its committed rows
#   make estimators     the estimator comparison (analysis/ESTIMATORS.md; part of make all)
#   make identifiability the limit under noise (analysis/IDENTIFIABILITY.md; part of make all)
#   make design         the experiment design (analysis/DESIGN.md; part of make all)
#   make validate       the held-out validation suite of drifter estimate (50 drifters x 4 records,
#                       and the paper's 4 cases x 400 records; analysis/VALIDATION.md, results/validation.csv)
#   make validate-sample its first 6 drifters x 2 records and 5 per paper case into a scratch folder (CI)
#   make online         every recursive estimator against the bound (analysis/ONLINE.md,
#                       results/online.csv; 400/100 records per case)
#   make online-sample  the same with 2 records per group and a 60-s long track, into a scratch folder (CI)
#   make control        (part of make all) the motion modes under constant rudder angles, 61 x 61 pairs
#                       (analysis/CONTROL.md, results/control-modes.csv, figures/control-modes-*.svg),
#                       then the reachable set and lane changes under feedback, 4 seeds per variant
#                       (analysis/STEERING.md, results/control.csv, results/control-envelope.csv,
#                       figures/control-envelope.svg, figures/control-lanes.svg)
#   make control-full   the steering study with 50 seeds per variant (analysis/STEERING-50.md,
#                       results/control-50.csv; not part of make control)
#   make control-sample both at a small size into a scratch folder (CI)
#   make timings        a fresh clone's make figures, make test and build footprint, timed and
#                       written into README.md and docs/timings.md (about 20 min)
#   make check-engines  both sweep engines on every grid point, and the tolerance study
#   make lint           rustfmt and clippy, as CI checks them
#   make ci             what CI runs on a clean clone (.ci/run)
#   make slurm-check    a small study on a real single-node Slurm (installs slurm and munge if missing)
#   make studies        every study file of analysis/studies/ on this machine, into results/studies/
#
# Stages: the compute stage (`drifter sweep|simulate|flow-profile`) writes data tables into
# $(DATA) from the scenario presets; the draw stage (`drifter figure ID`) writes one SVG from
# data only; `drifter summary` writes results/summary.{csv,md} and the README's summary section.
# Touching the core or the compute commands re-runs the compute stage; touching a figure module
# re-draws only its figures. The figure rules follow the registry in analysis/src/figures/mod.rs
# (`drifter registry`, whose `part` column says whether make figures or make all draws a figure);
# a test checks that they agree.

CARGO ?= cargo
# Points per side of every map, and (when set) a cap on the seed counts of the Monte Carlo
# studies (identifiability, experiment design, steering); unset, the committed sizes.
GRID ?= 101
SEEDS ?=
SEEDS_FLAG = $(if $(SEEDS),--seeds $(SEEDS))
DATA ?= results/data
FIG ?= figures
SUMMARY ?= results
EMBED ?= --embed-into README.md
BENCH_EMBED ?= --embed-into docs/performance.md
REPORT ?= analysis/REPRODUCTION.md
ESTIMATORS_REPORT ?= analysis/ESTIMATORS.md
NOISE_GRID ?= 21
IDENTIFIABILITY_REPORT ?= analysis/IDENTIFIABILITY.md
IDENTIFIABILITY_CSV ?= $(SUMMARY)/identifiability.csv
DESIGN_REPORT ?= analysis/DESIGN.md
DESIGN_CSV ?= $(SUMMARY)/design.csv
CONTROL_REPORT ?= analysis/CONTROL.md
STEERING_REPORT ?= analysis/STEERING.md
# The joint search: its committed summary, and the full table (not committed, about 60 MB).
SEARCH ?= results/repro-search
SEARCH_TABLES := $(addprefix $(SEARCH)/,held-out.csv refined.csv sensitivity.csv summary.csv check-rows.csv)
SEARCH_FULL ?= target/repro-search

# The pipeline binary is the test build's (workspace code optimised), so CI compiles once.
DRIFTER := target/debug/drifter

CASES := parabolic-constant parabolic-sinusoidal uniform-constant uniform-sinusoidal
CORE_SRC := $(wildcard src/*.rs src/*/*.rs) Cargo.toml
COMPUTE_SRC := $(wildcard analysis/src/main.rs analysis/src/cli/*.rs analysis/src/cli/*/*.rs analysis/src/io/*.rs analysis/src/study/*.rs analysis/src/tools/*.rs) analysis/src/paths.rs analysis/src/seeds.rs analysis/src/error.rs analysis/Cargo.toml
DRAW_COMMON := analysis/src/figures/mod.rs analysis/src/figures/common.rs analysis/src/io/data.rs analysis/src/paths.rs
SWEEPS := $(CASES:%=$(DATA)/sweep-%.csv)
TRAJECTORIES := $(CASES:%=$(DATA)/trajectory-%.csv)

# The laws of the estimator comparison come from the binary (`drifter laws`, which reads the
# core's one list of laws) through a generated fragment; make builds it first and restarts.
# Goals that draw nothing (test, lint, bench) do not need it.
LAWS_MK ?= target/laws.mk
ifneq ($(filter-out help test lint install bench bench-instructions bench-check bench-record ci build figures figures-quick reproduction timings,$(or $(MAKECMDGOALS),help)),)
-include $(LAWS_MK)
endif
ESTIMATOR_MAPS := $(foreach l,$(LAWS),$(foreach c,$(CASES),estimators-$(l)-$(c)))
ESTIMATOR_DATA := $(ESTIMATOR_MAPS:%=$(DATA)/%.csv) $(CASES:%=$(DATA)/estimators-conditioning-%.csv) \
	$(DATA)/estimators-summary.csv
ESTIMATOR_FIGURES := $(ESTIMATOR_MAPS:%=$(FIG)/%.svg) $(FIG)/estimators-summary.svg \
	$(CASES:%=$(FIG)/estimators-conditioning-%.svg)

IDENTIFIABILITY_FIGURES := $(FIG)/identifiability-bound.svg $(FIG)/identifiability-rms.svg \
	$(FIG)/identifiability-efficiency.svg $(CASES:%=$(FIG)/identifiability-ellipses-%.svg)

FLOWS := parabolic uniform
DESIGN_FIGURES := $(FIG)/design-bound.svg $(FLOWS:%=$(FIG)/design-schedule-%.svg) $(FLOWS:%=$(FIG)/design-map-%.svg)

# The paper's figures (registry part `paper`) and those of the studies beyond it (part `beyond`).
PAPER_FIGURES := $(FIG)/fig2-flow-profile.svg \
	$(FIG)/fig3-parabolic-constant.svg $(FIG)/fig4-parabolic-sinusoidal.svg \
	$(FIG)/fig5-uniform-constant.svg $(FIG)/fig6-uniform-sinusoidal.svg \
	$(FIG)/fig7-spectra-phi22.svg $(FIG)/fig7-spectra-phi22-db.svg $(FIG)/fig7-spectra-all.svg \
	$(CASES:%=$(FIG)/extra-trajectory-%.svg) \
	$(FIG)/repro-sensitivity.svg $(CASES:%=$(FIG)/repro-trench-%.svg) \
	$(FIG)/repro-search-pareto.svg $(FIG)/repro-search-sensitivity.svg
BEYOND_FIGURES := $(IDENTIFIABILITY_FIGURES) \
	$(DESIGN_FIGURES) \
	$(ESTIMATOR_FIGURES) \
	$(FIG)/bench-history.svg

.PHONY: help install all all-quick test timings figures figures-quick bench bench-instructions bench-check bench-record lint ci check-engines build reproduction \
	repro-search repro-search-slurm repro-search-check \
	estimators identifiability design slurm-check studies study-files validate validate-sample \
	online online-sample control control-full control-sample

.DEFAULT_GOAL := help
help:
	@awk '/^#/ { sub(/^# ?/, ""); print; next } { exit }' $(firstword $(MAKEFILE_LIST))

test:
	$(CARGO) test --workspace

# An optimised `drifter` in cargo's bin folder (~/.cargo/bin), so that the README's commands run
# as written; the pipeline itself keeps using the test-profile build under target/.
install:
	$(CARGO) install --path analysis --locked

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings

bench:
	$(CARGO) bench --workspace

# Instruction counts of benches/instructions.rs under valgrind (gungraun), as JSON lines. The
# runner binary must match the gungraun dev-dependency: GUNGRAUN_RUNNER points to it when it is
# not on PATH (.ci/run installs it into target/gungraun-runner).
GUNGRAUN_VERSION := 0.18.2
GUNGRAUN_RUNNER ?= $(firstword $(abspath $(wildcard target/gungraun-runner/bin/gungraun-runner)) gungraun-runner)
BENCH_JSON := target/bench-instructions.jsonl
BENCH_THRESHOLD ?= 0.03
# The instruction benchmarks are built with the test profile: the build of the pipeline binary
# that runs make figures (workspace optimised, dependencies not, debug assertions and overflow
# checks on), which make test has already compiled, so bench-check compiles only the benchmark
# itself (--workspace: the same feature set as make test, or cargo would rebuild the core). Counts
# of different profiles are never compared (benches/history.csv has the column).
BENCH_PROFILE ?= test
# The criterion benchmarks timed beside the counts (their ids are mapped in cli/bench.rs).
CRITERION_FILTER := ^(rhs/|simulate/|convergence_time/|fisher/|superposition/basis)

bench-instructions: | build
	@mkdir -p target
	GUNGRAUN_RUNNER=$(GUNGRAUN_RUNNER) $(CARGO) bench --workspace --profile $(BENCH_PROFILE) --bench instructions -- --output-format=json > $(BENCH_JSON).tmp
	mv $(BENCH_JSON).tmp $(BENCH_JSON)

bench-check: bench-instructions | build
	$(DRIFTER) bench check --instructions $(BENCH_JSON) --history benches/history.csv --profile $(BENCH_PROFILE) --threshold $(BENCH_THRESHOLD)

bench-record: bench-instructions | build
	$(CARGO) bench --bench simulation -- '$(CRITERION_FILTER)'
	$(CARGO) bench --bench sweep -- '$(CRITERION_FILTER)'
	$(DRIFTER) bench record --instructions $(BENCH_JSON) --criterion target/criterion --history benches/history.csv --profile $(BENCH_PROFILE) \
		--commit "$$(git rev-parse --short HEAD)$$(git diff --quiet HEAD -- src benches/*.rs Cargo.toml Cargo.lock || echo +dirty)" --date "$$(date -u +%F)"

# The binary is built by the same command as the tests (`cargo test --workspace --no-run`):
# one feature set, one profile, so `make figures` then `make test` compiles every crate once.
build:
	$(CARGO) test --workspace --no-run

figures: $(PAPER_FIGURES) $(SUMMARY)/summary.csv $(REPORT)

# (control: its outputs are defined with its rules below; a variable in a prerequisite list is
# expanded where the rule is read, so the target is named instead.)
all: figures $(BEYOND_FIGURES) $(SUMMARY)/estimators.csv $(ESTIMATORS_REPORT) \
	$(IDENTIFIABILITY_CSV) $(IDENTIFIABILITY_REPORT) $(DESIGN_CSV) $(DESIGN_REPORT) control

QUICK := GRID=21 DATA=results/quick/data FIG=results/quick/figures SUMMARY=results/quick EMBED= \
	REPORT=results/quick/REPRODUCTION.md ESTIMATORS_REPORT=results/quick/ESTIMATORS.md NOISE_GRID=11 \
	IDENTIFIABILITY_REPORT=results/quick/IDENTIFIABILITY.md DESIGN_REPORT=results/quick/DESIGN.md BENCH_EMBED= \
	CONTROL_REPORT=results/quick/CONTROL.md STEERING_REPORT=results/quick/STEERING.md

figures-quick:
	$(MAKE) figures $(QUICK)

all-quick:
	$(MAKE) all $(QUICK) SEEDS=4

$(LAWS_MK): $(CORE_SRC) | build
	@mkdir -p $(dir $@)
	echo "LAWS := $$($(DRIFTER) laws | tr '\n' ' ')" > $@

# ---- compute stage: data tables from the scenario presets
# The four maps in one run (one process start and one table library set-up instead of four).
$(SWEEPS) &: $(CORE_SRC) $(COMPUTE_SRC) | build
	$(DRIFTER) sweep --all-cases --grid $(GRID) --engine superposition --out-dir $(DATA)

$(DATA)/trajectory-%.csv: $(CORE_SRC) $(COMPUTE_SRC) | build
	$(DRIFTER) simulate --case $* --sample-interval 0.01 --out $@

$(DATA)/flow-profile.csv: $(CORE_SRC) $(COMPUTE_SRC) | build
	$(DRIFTER) flow-profile --out $@

# The reproduction study (73 s at 101 x 101 in the clean-clone CI of 2026-12-15, 2 cores): sensitivity scan, calibration, claims.
reproduction: $(REPORT) $(FIG)/repro-sensitivity.svg $(CASES:%=$(FIG)/repro-trench-%.svg)

$(DATA)/repro-sensitivity.csv $(REPORT) &: $(CORE_SRC) $(COMPUTE_SRC) $(wildcard analysis/src/studies/reproduction/*.rs) analysis/src/report/reproduction.rs analysis/src/report/templates/reproduction.md analysis/src/spectra.rs $(SEARCH_TABLES) | build
	$(DRIFTER) reproduce --grid $(GRID) --scan-out $(DATA)/repro-sensitivity.csv --report $(REPORT) --search $(SEARCH)

# The joint search (analysis/studies/repro-search.toml, 10^5 members of a Sobol design on the
# two parabolic-flow cases, 41 x 41): the full table into $(SEARCH_FULL), then its summary
# (held-out claims of every member within 0.2 s of both means, Nelder-Mead refinement on
# 101 x 101, one-at-a-time sensitivity) into the committed $(SEARCH).
repro-search: build
	$(DRIFTER) study run analysis/studies/repro-search.toml --out-dir $(SEARCH_FULL)
	$(DRIFTER) repro-search summarise --table $(SEARCH_FULL)/repro-search.csv --out-dir $(SEARCH)

# The same search on a real single-node Slurm, split into $(SEARCH_SLURM_SHARDS) shards, compared
# byte for byte with the table of make repro-search; prints the Slurm wall time. By default only
# array tasks $(SEARCH_SLURM_TASKS) run (a tenth of the search, about 5 min); SEARCH_SLURM_TASKS=
# (empty) runs every shard and the merge (as long as make repro-search).
SEARCH_SLURM_SHARDS ?= 20
SEARCH_SLURM_TASKS ?= 1-2
repro-search-slurm: build
	SLURM_CHECK_TIMEOUT_S=10800 SLURM_CHECK_LOCAL=$(SEARCH_FULL) SLURM_CHECK_TASKS=$(SEARCH_SLURM_TASKS) \
		SLURM_CHECK_KEEP=$(SEARCH_FULL)/slurm \
		bash analysis/slurm/check.sh analysis/studies/repro-search.toml $(SEARCH_SLURM_SHARDS)

# Every 499th member of the search (201 members, 402 rows), re-run and compared byte for byte
# with its committed rows (CI).
repro-search-check: build
	$(DRIFTER) repro-search check --rows $(SEARCH)/check-rows.csv

$(DATA)/repro-search-held-out.csv $(DATA)/repro-search-sensitivity.csv &: $(SEARCH_TABLES) $(COMPUTE_SRC) | build
	$(DRIFTER) repro-search export --from $(SEARCH) --data $(DATA)

$(FIG)/repro-search-pareto.svg: $(DATA)/repro-search-held-out.csv analysis/src/figures/search_fig.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure repro-search-pareto --data $(DATA) --out $@

$(FIG)/repro-search-sensitivity.svg: $(DATA)/repro-search-sensitivity.csv analysis/src/figures/search_fig.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure repro-search-sensitivity --data $(DATA) --out $@

# The estimator comparison (21 s there): every law on the four cases, gain sensitivity, noise.
estimators: $(ESTIMATORS_REPORT) $(ESTIMATOR_FIGURES)

$(ESTIMATOR_DATA) $(SUMMARY)/estimators.csv $(ESTIMATORS_REPORT) &: $(CORE_SRC) $(COMPUTE_SRC) $(wildcard analysis/src/studies/estimators/*.rs) analysis/src/report/estimators.rs | build
	$(DRIFTER) estimators --grid $(GRID) --noise-grid $(NOISE_GRID) --data $(DATA) --csv $(SUMMARY)/estimators.csv --report $(ESTIMATORS_REPORT)

# The identifiability study (370 s there): Cramér–Rao bound, record lengths,
# leave-one-out, and the Monte Carlo of the MLE, the EKF and every law (924 records).
identifiability: $(IDENTIFIABILITY_REPORT) $(IDENTIFIABILITY_FIGURES)

$(DATA)/identifiability.csv $(DATA)/identifiability-ellipses.csv $(IDENTIFIABILITY_CSV) $(IDENTIFIABILITY_REPORT) &: $(CORE_SRC) $(COMPUTE_SRC) $(wildcard analysis/src/studies/identifiability/*.rs) $(wildcard analysis/src/report/identifiability/*.rs) analysis/src/report/templates/identifiability.md | build
	$(DRIFTER) identifiability --grid $(GRID) $(SEEDS_FLAG) --data $(DATA) --csv $(IDENTIFIABILITY_CSV) --report $(IDENTIFIABILITY_REPORT)

# The experiment design (385 s there): A-optimal schedules of two families against
# the paper's inputs, both flows, two sensors, 10/30/60 s; Monte Carlo on the best design.
design: $(DESIGN_REPORT) $(DESIGN_FIGURES)

$(DATA)/design.csv $(DATA)/design-schedules.csv $(FLOWS:%=$(DATA)/design-map-%.csv) $(DESIGN_CSV) $(DESIGN_REPORT) &: $(CORE_SRC) $(COMPUTE_SRC) $(wildcard analysis/src/studies/design/*.rs) analysis/src/studies/identifiability/monte_carlo.rs analysis/src/report/design.rs analysis/src/report/templates/design.md | build
	$(DRIFTER) design-study --grid $(GRID) $(SEEDS_FLAG) --data $(DATA) --csv $(DESIGN_CSV) --report $(DESIGN_REPORT)

# ---- draw stage: one rule per registry entry
$(FIG)/fig2-flow-profile.svg: $(DATA)/flow-profile.csv analysis/src/figures/flow_profile.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure fig2 --data $(DATA) --out $@

$(FIG)/fig3-parabolic-constant.svg: $(DATA)/sweep-parabolic-constant.csv analysis/src/figures/convergence_map.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure fig3 --data $(DATA) --out $@

$(FIG)/fig4-parabolic-sinusoidal.svg: $(DATA)/sweep-parabolic-sinusoidal.csv analysis/src/figures/convergence_map.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure fig4 --data $(DATA) --out $@

$(FIG)/fig5-uniform-constant.svg: $(DATA)/sweep-uniform-constant.csv analysis/src/figures/convergence_map.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure fig5 --data $(DATA) --out $@

$(FIG)/fig6-uniform-sinusoidal.svg: $(DATA)/sweep-uniform-sinusoidal.csv analysis/src/figures/convergence_map.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure fig6 --data $(DATA) --out $@

$(FIG)/fig7-spectra-phi22.svg: $(TRAJECTORIES) analysis/src/figures/spectra_fig.rs analysis/src/spectra.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure fig7 --data $(DATA) --out $@

$(FIG)/fig7-spectra-phi22-db.svg: $(TRAJECTORIES) analysis/src/figures/spectra_fig.rs analysis/src/spectra.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure fig7-db --data $(DATA) --out $@

$(FIG)/fig7-spectra-all.svg: $(TRAJECTORIES) analysis/src/figures/spectra_fig.rs analysis/src/spectra.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure fig7-all --data $(DATA) --out $@

$(FIG)/extra-trajectory-%.svg: $(DATA)/trajectory-%.csv analysis/src/figures/trajectory_fig.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure trajectory-$* --data $(DATA) --out $@

$(FIG)/repro-sensitivity.svg: $(DATA)/repro-sensitivity.csv analysis/src/figures/sensitivity_fig.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure repro-sensitivity --data $(DATA) --out $@

$(FIG)/repro-trench-%.svg: $(DATA)/sweep-%.csv analysis/src/figures/convergence_map.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure repro-trench-$* --data $(DATA) --out $@

$(FIG)/estimators-summary.svg: $(DATA)/estimators-summary.csv analysis/src/figures/estimators_fig.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure estimators-summary --data $(DATA) --out $@

$(FIG)/estimators-conditioning-%.svg: $(DATA)/estimators-conditioning-%.csv analysis/src/figures/estimators_fig.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure estimators-conditioning-$* --data $(DATA) --out $@

$(FIG)/estimators-%.svg: $(DATA)/estimators-%.csv analysis/src/figures/convergence_map.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure estimators-$* --data $(DATA) --out $@

$(FIG)/identifiability-%.svg: $(DATA)/identifiability.csv analysis/src/figures/identifiability_fig.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure identifiability-$* --data $(DATA) --out $@

$(DATA)/bench-history.csv: benches/history.csv $(COMPUTE_SRC) | build
	$(DRIFTER) bench export --history benches/history.csv --out $@ $(BENCH_EMBED)

$(FIG)/bench-history.svg: $(DATA)/bench-history.csv analysis/src/figures/bench_fig.rs analysis/src/io/bench_history.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure bench-history --data $(DATA) --out $@

$(FIG)/design-bound.svg: $(DATA)/design.csv analysis/src/figures/design_fig.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure design-bound --data $(DATA) --out $@

$(FIG)/design-schedule-%.svg: $(DATA)/design-schedules.csv analysis/src/figures/design_fig.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure design-schedule-$* --data $(DATA) --out $@

$(FIG)/design-map-%.svg: $(DATA)/design-map-%.csv analysis/src/figures/design_fig.rs analysis/src/figures/convergence_map.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure design-map-$* --data $(DATA) --out $@

$(FIG)/identifiability-ellipses-%.svg: $(DATA)/sweep-%.csv $(DATA)/identifiability-ellipses.csv analysis/src/figures/identifiability_fig.rs analysis/src/figures/convergence_map.rs $(DRAW_COMMON) | build
	$(DRIFTER) figure identifiability-ellipses-$* --data $(DATA) --out $@

# ---- numbers
$(SUMMARY)/summary.csv: $(SWEEPS) analysis/src/studies/summary.rs | build
	$(DRIFTER) summary --data $(DATA) --out $(SUMMARY)/summary.csv --markdown $(SUMMARY)/summary.md $(EMBED)

# ---- full-resolution cross-checks of the sweep engines (about a minute)
check-engines: build
	$(DRIFTER) check-engines --grid 101 --out results/engine-agreement.md
	$(DRIFTER) refine --grid 101 --factor 10 --out results/numerical-convergence.md

# ---- the built-in studies written out as study files (for clusters); a test checks they match
study-files: build
	@for s in repro-sensitivity repro-calibration estimators-noise repro-search; do \
		$(DRIFTER) study export $$s --out analysis/studies/$$s.toml || exit 1; done

# ---- studies at scale
STUDIES := $(wildcard analysis/studies/*.toml)

studies: build
	@for s in $(STUDIES); do $(DRIFTER) study run $$s --out-dir results/studies || exit 1; done

# Starts slurmctld, slurmd and munged on loopback from a throw-away configuration, runs
# analysis/studies/slurm-check.toml as a 4-task array plus a dependent merge, compares the
# merged table with an unsharded run byte for byte, and stops the daemons (about 15 s).
slurm-check: build
	bash analysis/slurm/check.sh

# The held-out validation suite: estimates on a seeded family of drifters the estimator was not
# developed on, each record through the track path of `drifter estimate`.
VALIDATION_MEMBERS ?= 50
VALIDATION_RECORDS ?= 4
validate: build
	$(DRIFTER) validate --members $(VALIDATION_MEMBERS) --records $(VALIDATION_RECORDS) \
		--csv results/validation.csv --report analysis/VALIDATION.md --check

validate-sample: build
	@scratch=$$(mktemp -d); \
	$(DRIFTER) validate --members 6 --records 2 --paper-records 5 --csv $$scratch/validation.csv \
		--report $$scratch/VALIDATION.md --check; status=$$?; rm -rf $$scratch; exit $$status

# The online-estimation study: the EKF, iterated EKF, unscented KF and moving-horizon MLE on
# 400 records per case at the default noise and 100 at each other level and sensor, and one
# 1-h track. `drifter estimate` reports the coverage it measured (read at build time from
# results/online.csv), so a rerun is followed by a rebuild.
online: build
	$(DRIFTER) online-study --csv $(SUMMARY)/online.csv --report analysis/ONLINE.md

online-sample: build
	@mkdir -p target/online-sample
	$(DRIFTER) online-study --default-seeds 2 --other-seeds 1 --gnss-seeds 1 --long-track-s 60 \
		--csv target/online-sample/online.csv --report target/online-sample/ONLINE.md

# The motion modes: 61 x 61 constant rudder pairs, both flows, three cross-stream starts in the
# parabolic flow and one in the uniform. Then the steering study: the reachable set by feedback
# and lane changes and heading holds, 4 seeds per variant. Both are part of make all. Their
# outputs are all committed, so a stamp in the (uncommitted) data folder makes a fresh clone run
# them, as every other study of make all runs there.
CONTROL_OUTPUTS := $(SUMMARY)/control-modes.csv $(CONTROL_REPORT) $(FLOWS:%=$(FIG)/control-modes-%.svg) \
	$(DATA)/control-modes.stamp
STEERING_OUTPUTS := $(SUMMARY)/control.csv $(SUMMARY)/control-envelope.csv $(STEERING_REPORT) \
	$(FIG)/control-envelope.svg $(FIG)/control-lanes.svg $(DATA)/steering.stamp
control: $(CONTROL_OUTPUTS) $(STEERING_OUTPUTS)

$(CONTROL_OUTPUTS) &: $(CORE_SRC) $(COMPUTE_SRC) analysis/src/studies/control.rs analysis/src/report/control.rs analysis/src/figures/control_fig.rs | build
	$(DRIFTER) control-study --csv $(SUMMARY)/control-modes.csv --report $(CONTROL_REPORT) --figures $(FIG)
	@mkdir -p $(DATA) && touch $(DATA)/control-modes.stamp

$(STEERING_OUTPUTS) &: $(CORE_SRC) $(COMPUTE_SRC) analysis/src/studies/steering.rs $(wildcard analysis/src/studies/steering/*.rs) analysis/src/report/steering.rs analysis/src/figures/steering_fig.rs | build
	$(DRIFTER) steering-study $(SEEDS_FLAG) --csv $(SUMMARY)/control.csv --envelope-csv $(SUMMARY)/control-envelope.csv \
		--report $(STEERING_REPORT) --figures $(FIG)
	@mkdir -p $(DATA) && touch $(DATA)/steering.stamp

# The steering study with 50 seeds per variant (its figures go to a scratch folder; the
# pipeline's are make control's).
control-full: build
	@mkdir -p target/control-full
	$(DRIFTER) steering-study --seeds 50 --csv $(SUMMARY)/control-50.csv \
		--envelope-csv target/control-full/control-envelope.csv \
		--report analysis/STEERING-50.md --figures target/control-full

control-sample: build
	@mkdir -p target/control-sample
	$(DRIFTER) control-study --points 5 --csv target/control-sample/control-modes.csv \
		--report target/control-sample/CONTROL.md --figures target/control-sample
	$(DRIFTER) steering-study --seeds 1 --horizon 20 --csv target/control-sample/control.csv \
		--envelope-csv target/control-sample/control-envelope.csv \
		--report target/control-sample/STEERING.md --figures target/control-sample

ci:
	bash .ci/run

# A fresh clone of HEAD in a scratch folder: make figures, then make test, each timed, the build's
# footprint and the binary's size; written into README.md (between its timings markers) and
# docs/timings.md. Not part of CI (the times are this machine's).
timings:
	bash analysis/scripts/timings.sh
