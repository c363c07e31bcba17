# Thin driver over CMake. `make demo` and `make test` install what is missing first.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release
# Warnings are errors in CI (the variable CI set, as .ci/run does): passed on every configure, so a
# build folder made outside CI turns them on when CI reuses it. WERROR=ON|OFF overrides.
WERROR ?= $(if $(CI),ON,OFF)
# `make test SANITIZE=address,undefined`: a separate build in $(SANITIZE_DIR) of only what
# `ctest -L cpu` needs (target cpu_tests), then that label (docs/testing.md, "Sanitizers").
SANITIZE ?=
SANITIZE_DIR ?= build-asan

.PHONY: deps configure build test test-sanitize lint demo bench fuzz clean

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD_DIR) $(CMAKE_FLAGS) -DLIGHTLOC_WERROR=$(WERROR) > $(BUILD_DIR).configure.log 2>&1 \
	  || (cat $(BUILD_DIR).configure.log; exit 1)

build: configure
	@cmake --build $(BUILD_DIR) -j$(JOBS)

# The whole suite on lavapipe with the validation layer on (set per test by cmake/Testing.cmake);
# with SANITIZE set, the cpu label of the sanitizer build instead.
ifeq ($(SANITIZE),)
test: build
	@cd $(BUILD_DIR) && ctest -j$(JOBS) --output-on-failure --timeout 900
else
test: test-sanitize
endif

# RelWithDebInfo: optimized as the release build is, with line numbers in the reports, the tests
# included (LIGHTLOC_TEST_OPTIMIZATION empty: one set of flags for all the sanitizers check).
# The suppressions are the fuzz build's (a libhdf5 leak on corrupt files, tests/fuzz/lsan.supp).
# ASan leaves fatal signals to the process: the child-process tests crash children on purpose
# (raise(SIGSEGV), a libhdf5 crash) and check that the parent sees the signal; an access error is
# still reported where it happens. The mpi tests run without leak checking: Open MPI leaves about
# 120 kB of its own (libmpi and its unloaded plugins, frames LSan cannot name) at MPI_Finalize.
SANITIZE_ASAN_OPTIONS ?= handle_segv=0:handle_sigbus=0:handle_sigfpe=0
test-sanitize: deps
	@mkdir -p $(SANITIZE_DIR)
	@cmake -S . -B $(SANITIZE_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLIGHTLOC_SANITIZE=$(SANITIZE) \
	  -DLIGHTLOC_TEST_OPTIMIZATION= -DLIGHTLOC_WERROR=$(WERROR) > $(SANITIZE_DIR)/configure.log 2>&1 || (cat $(SANITIZE_DIR)/configure.log; exit 1)
	@cmake --build $(SANITIZE_DIR) -j$(JOBS) --target cpu_tests
	@cd $(SANITIZE_DIR) && ASAN_OPTIONS=$(SANITIZE_ASAN_OPTIONS):detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/fuzz/lsan.supp ctest -L cpu -LE mpi -j$(JOBS) --output-on-failure --timeout 900
	@cd $(SANITIZE_DIR) && ASAN_OPTIONS=$(SANITIZE_ASAN_OPTIONS):detect_leaks=0 UBSAN_OPTIONS=print_stacktrace=1 \
	  ctest -L cpu -L mpi -j$(JOBS) --output-on-failure --timeout 900

# clang-format on every C++ file (LINT_FILES=changed: the lines changed against $(LINT_BASE)),
# then clang-tidy (.clang-tidy) on the library sources through the build's compile_commands.json.
LINT_BASE ?= main
LINT_FILES ?= all
lint: configure
	@bash scripts/lint.sh $(BUILD_DIR) $(LINT_BASE) $(LINT_FILES)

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
	  -DLIGHTLOC_BUILD_TOOLS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLIGHTLOC_WERROR=OFF > $(FUZZ_DIR)/configure.log 2>&1 \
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
