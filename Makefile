# Thin driver over CMake. `make demo` and `make test` install what is missing first.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release

.PHONY: deps configure build test demo bench fuzz clean

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD_DIR) $(CMAKE_FLAGS) > $(BUILD_DIR).configure.log 2>&1 || (cat $(BUILD_DIR).configure.log; exit 1)

build: configure
	@cmake --build $(BUILD_DIR) -j$(JOBS)

# The whole suite on lavapipe with the validation layer on (set per test by cmake/Testing.cmake).
test: build
	@cd $(BUILD_DIR) && ctest -j$(JOBS) --output-on-failure --timeout 900

# libFuzzer with ASan + UBSan on every reader of untrusted files (docs/testing.md, "Fuzzing"): a clang
# build in $(FUZZ_DIR), then each target for FUZZ_RUNS executions or FUZZ_SECONDS, whichever first.
FUZZ_DIR ?= build-fuzz
FUZZ_RUNS ?= 1000000
FUZZ_SECONDS ?= 600
FUZZ_TARGETS ?= manifest scan pcd ply pose h5_poses tensor_file
fuzz:
	@bash scripts/install-deps.sh --fuzz
	@mkdir -p $(FUZZ_DIR)
	@CC=clang CXX=clang++ cmake -S . -B $(FUZZ_DIR) -DLIGHTLOC_FUZZ=ON -DLIGHTLOC_BUILD_TESTS=OFF \
	  -DLIGHTLOC_BUILD_TOOLS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo > $(FUZZ_DIR)/configure.log 2>&1 \
	  || (cat $(FUZZ_DIR)/configure.log; exit 1)
	@cmake --build $(FUZZ_DIR) -j$(JOBS) --target $(addsuffix _fuzz,$(FUZZ_TARGETS))
	@FUZZ_RUNS=$(FUZZ_RUNS) FUZZ_SECONDS=$(FUZZ_SECONDS) bash scripts/fuzz.sh $(FUZZ_DIR) $(FUZZ_TARGETS)

# The main job on the built-in default scene.
demo: build
	@bash scripts/demo.sh $(BUILD_DIR)

# Performance figures next to their peers (see README, Performance).
bench: build
	@$(BUILD_DIR)/bin/lightloc-bench gemm

clean:
	rm -rf $(BUILD_DIR) $(BUILD_DIR).configure.log
