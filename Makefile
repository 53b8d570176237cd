# The two commands a fresh clone needs:
#   make run    set up .venv, build, run the paper scenario headless in SUMO (runs/paper_straight_eps_0_1)
#   make test   set up .venv, build, run every test (real SUMO, real Zenoh)
SHELL := /bin/bash
BIN := target/release/platoon
SCENARIO := sumo_scenarios/paper_straight/eps_0_1.toml
OUT := runs/paper_straight_eps_0_1

.PHONY: run test venv build bench lint

run: venv build
	$(BIN) run $(SCENARIO) --out $(OUT)

test: venv build
	PLATOON_REQUIRE_PYTHON=1 cargo test --release


venv:
	bash python_bridge/setup_venv.sh

build:
	cargo build --release

bench: venv build
	cargo bench

lint:
	cargo fmt --check
	cargo clippy --release --all-targets -- -D warnings
