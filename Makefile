# Two commands: `make run` (the main job) and `make test` (ruff, mypy, pytest).
# Both run `make setup` first, which is idempotent (scripts/setup.sh).
VENV := .venv

.PHONY: setup run test bench clean

setup:
	@bash scripts/setup.sh

run: setup
	@bash scripts/run.sh

test: setup
	@bash scripts/test.sh

bench: setup
	@bash scripts/bench.sh

clean:
	rm -rf build $(VENV) .pytest_cache .mypy_cache .ruff_cache *.egg-info
