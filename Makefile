# drifter: build, test, benchmark and regenerate the paper's results.
#
#   make test      core library and analysis crate tests (what CI runs)
#   make figures   regenerate every figure and table of the paper
#   make bench     criterion benchmarks
#   make lint      rustfmt and clippy, as CI checks them

CARGO ?= cargo

.PHONY: all test figures bench lint ci check-engines

all: test

test:
	$(CARGO) test --workspace

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings

bench:
	$(CARGO) bench --workspace

# The sweep and plotting stages are not part of the pipeline yet: this target builds the CLI
# and says so, rather than writing anything into figures/ or results/.
figures:
	$(CARGO) build --release -p drifter-analysis
	@echo "make figures: the drifter CLI is built (target/release/drifter); the sweep and"
	@echo "plot stages that write figures/ and results/ are not implemented yet."

# Full-resolution cross-checks of the sweep engines (about a minute).
DRIFTER := target/release/drifter
$(DRIFTER): $(shell find src analysis/src -name '*.rs') Cargo.toml analysis/Cargo.toml
	$(CARGO) build --release -p drifter-analysis

check-engines: $(DRIFTER)
	$(DRIFTER) check-engines --grid 101 --out results/engine-agreement.md
	$(DRIFTER) refine --grid 101 --factor 10 --out results/numerical-convergence.md

ci: lint test
