# The two commands a fresh clone needs:
#   make run    set up .venv, build, run the paper scenario headless in SUMO (runs/paper_straight_eps_0_1)
#   make test   set up .venv, build, run every test (real SUMO, real Zenoh)
SHELL := /bin/bash
BIN := target/release/platoon
SCENARIO := sumo_scenarios/paper_straight/eps_0_1.toml
OUT := runs/paper_straight_eps_0_1

.PHONY: run test venv system build build-tests ready ready-tests bench lint docs
# Debian packages the display and browser tests need: Xvfb (sumo-gui) and Chromium (the dashboard).
SYSTEM_PACKAGES := xvfb chromium fonts-dejavu-core

run: ready
	$(BIN) run $(SCENARIO) --out $(OUT)

test: ready-tests
	PLATOON_REQUIRE_PYTHON=1 cargo test --release

# The venv and the packages come over the network while cargo uses the cores: side by side.
ready:
	@$(MAKE) --no-print-directory -j2 venv build

ready-tests:
	@$(MAKE) --no-print-directory -j3 system venv build-tests


venv:
	bash python_bridge/setup_venv.sh

system:
	@if command -v Xvfb >/dev/null && command -v chromium >/dev/null; then \
		echo "system: Xvfb and chromium are installed"; \
	else \
		sudo=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
		$$sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
		$$sudo apt-get install -y -qq --no-install-recommends $(SYSTEM_PACKAGES) \
		|| { echo "system: could not install $(SYSTEM_PACKAGES) with apt-get" >&2; exit 1; }; \
	fi

build:
	cargo build --release

# Everything `cargo test --release` runs, the binary included.
build-tests:
	cargo test --release --no-run

bench: venv build
	cargo bench

lint:
	cargo fmt --check
	cargo clippy --release --all-targets -- -D warnings

# The guide (docs/src) as a book in docs/book, when mdbook is installed; CI does not need it.
docs:
	@if command -v mdbook >/dev/null; then mdbook build docs; \
	else echo "docs: mdbook is not installed (cargo install mdbook --locked); the guide reads as Markdown in docs/src"; fi
