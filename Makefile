# drifter: build, test, benchmark and regenerate the paper's results.
#
#   make test      core library and analysis crate tests (what CI runs)
#   make figures   regenerate every figure and table of the paper
#   make bench     criterion benchmarks
#   make lint      rustfmt and clippy, as CI checks them

CARGO ?= cargo

.PHONY: all test figures bench lint ci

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

ci: lint test
