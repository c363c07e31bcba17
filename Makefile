# Thin driver over CMake. `make demo` and `make test` install what is missing first.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release

.PHONY: deps configure build test demo bench clean

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD_DIR) $(CMAKE_FLAGS) > $(BUILD_DIR).configure.log 2>&1 || (cat $(BUILD_DIR).configure.log; exit 1)

build: configure
	@cmake --build $(BUILD_DIR) -j$(JOBS)

# The whole suite on lavapipe with the validation layer on (set per test by cmake/Testing.cmake).
test: build
	@cd $(BUILD_DIR) && ctest -j$(JOBS) --output-on-failure --timeout 900

# The main job on the built-in default scene.
demo: build
	@bash scripts/demo.sh $(BUILD_DIR)

# Performance figures next to their peers (see README, Performance).
bench: build
	@$(BUILD_DIR)/bin/lightloc-bench gemm

clean:
	rm -rf $(BUILD_DIR) $(BUILD_DIR).configure.log
