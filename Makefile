# Thin wrappers around scripts/dev (which also works where make is not installed).
# `make run ARGS="--participant-screen 1"` passes options to `woz-app desk`.

.PHONY: run test setup system-deps lint pytest screenshot clean

run:
	scripts/dev run $(ARGS)

test:
	scripts/dev test $(ARGS)

setup:
	scripts/dev setup

system-deps:
	scripts/dev system-deps

lint:
	scripts/dev lint

pytest:
	scripts/dev pytest $(ARGS)

screenshot:
	scripts/dev screenshot

clean:
	rm -rf .pytest_cache .mypy_cache .ruff_cache .import_linter_cache .hypothesis build
