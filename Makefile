# pipescan top-level Makefile. `make demo` and `make test` are the quick start.
BUILD ?= build
JOBS ?= $(shell nproc)
CTEST_ARGS ?=

# Build and run-time libraries (Debian 12 package names).
DEPS_BUILD := cmake ninja-build g++ make pkg-config git libopencv-dev libpcl-dev libvtk9-dev libeigen3-dev \
  libceres-dev libboost-program-options-dev libopenexr-dev libgtest-dev libbenchmark-dev \
  nlohmann-json3-dev libdeflate-dev libspng-dev clang libfuzzer-14-dev \
  librosbag-dev pluginlib-dev librcpputils-dev libament-index-cpp-dev libsqlite3-dev libzstd-dev liblz4-dev libbz2-dev \
  libcairo2-dev libpango1.0-dev
# lld, which links the executables lean (CMakeLists.txt, PIPESCAN_LEAN_LINK).
DEPS_BUILD += lld
# three.js, which the viewer inlines into its page (docs/viewer.md).
DEPS_BUILD += libjs-three
# FFmpeg for video in and out (ingest's video input, pipesim --video-mbps: io/video_module.cpp).
DEPS_BUILD += libavcodec-dev libavformat-dev libavutil-dev libswscale-dev
# tesseract, which ingest runs to read a video's burnt-in counter (--overlay-box; its tests skip without it).
DEPS_BUILD += tesseract-ocr
# Peer tools the checks compare against (MeshLab, PCL, OpenEXR, VTK, scikit-learn, Chromium).
# Also the bag writers of tests/ingest (python3-rosbag, node for @mcap/core from npm, zstd, lz4).
# Tests that need one skip with a message when it is absent; CI installs them all.
DEPS_CHECK := meshlab xvfb xauth pcl-tools openexr python3-vtk9 python3-sklearn python3-numpy chromium opencv-doc time \
  python3-rosbag python3-sensor-msgs zstd lz4 nodejs \
  poppler-utils

.PHONY: all build deps deps-check test test-fast test-asan test-asan-quick sanitize-smoke fuzz fuzz-build fuzz-smoke demo bench clean help
# Prerequisites run one after the other, in the order written (apt before the build).
.NOTPARALLEL:
all: build

help:
	@echo "make deps        install missing Debian build packages (idempotent)"
	@echo "make deps-check  install the peer tools used by the checks (MeshLab, PCL tools, ...)"
	@echo "make / build     Release build into $(BUILD)/"
	@echo "make test        deps + deps-check + build + the whole CTest suite + sanitize-smoke (what CI runs)"
	@echo "make test-fast   build + the suite without the end-to-end tests (ctest -LE slow)"
	@echo "make demo        simulate the lab-445 sample and run the deployment pipeline on it"
	@echo "make bench       benchmarks (see docs/benchmarks.md)"
	@echo "make test-asan   unit and cli suites under ASan + UBSan (clang, $(ASAN_BUILD)/)"
	@echo "make test-asan-quick  most unit tests under ASan + UBSan, in a few minutes"
	@echo "make sanitize-smoke   the readers and their unit suites under ASan + UBSan, and a fuzz smoke run of them"
	@echo "make fuzz        every fuzz target for FUZZ_SECONDS (default $(FUZZ_SECONDS)) s (docs/reliability.md)"
	@echo "make fuzz-smoke  every fuzz target over its seeds + a fixed number of inputs (seed 1)"

deps:
	@.ci/install-deps $(DEPS_BUILD)

# A one-node Slurm cluster for pipelines/submit's test (tests/slurm/cluster.sh), with the peers.
DEPS_CHECK += slurm-wlm munge

deps-check:
	@.ci/install-deps $(DEPS_CHECK)

# The benchmarks are built by `make bench` only (the suite does not need them).
# Ninja when present (`make deps` installs it): it compiles a target's sources while the
# libraries it links are still being built, where Make's generator waits for them.
GENERATOR = $(if $(shell command -v ninja 2>/dev/null),-G Ninja,)

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) $(GENERATOR) -DCMAKE_BUILD_TYPE=Release -DPIPESCAN_BUILD_BENCH=OFF

build: $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j$(JOBS)

# Everything the suite uses is installed first (both steps are quick when it is present), so a
# fresh machine runs every check instead of skipping the peer comparisons.
test: deps deps-check build
	cd $(BUILD) && ctest -j$(JOBS) --output-on-failure $(CTEST_ARGS)
	$(MAKE) --no-print-directory sanitize-smoke

test-fast: build
	cd $(BUILD) && ctest -j$(JOBS) --output-on-failure -LE slow $(CTEST_ARGS)

demo: deps build
	@BUILD=$(BUILD) bash pipelines/demo.sh

bench: deps build
	cmake -S . -B $(BUILD) -DPIPESCAN_BUILD_BENCH=ON
	cmake --build $(BUILD) -j$(JOBS)
	@BUILD=$(BUILD) bash tests/bench/run.sh

# Sanitizer and fuzz builds (docs/reliability.md): clang, -O1, ASan + UBSan (UB aborts). One
# folder serves both by default: libcore is compiled once with the fuzzers' coverage
# instrumentation, and the unit and cli suites and the fuzz targets link it.
ASAN_BUILD ?= build-asan
FUZZ_BUILD ?= $(ASAN_BUILD)
FUZZ_SECONDS ?= 60
FUZZ_SMOKE_SECONDS ?= 5
# ccache keyed on paths relative to the checkout and not on the build folder (which it would
# hash with debug info), so another clone or worktree reuses the objects: a warm rebuild of
# libcore, unit_tests and the fuzz targets takes ~30 s instead of ~14 CPU-minutes.
SAN_CCACHE := env;CCACHE_BASEDIR=$(CURDIR);CCACHE_NOHASHDIR=true;ccache
SAN_CMAKE := -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only -DNDEBUG" \
  -DPIPESCAN_SANITIZE=address,undefined -DPIPESCAN_FUZZ=ON -DPIPESCAN_BUILD_BENCH=OFF \
  $(if $(shell command -v ccache),"-DCMAKE_CXX_COMPILER_LAUNCHER=$(SAN_CCACHE)" "-DCMAKE_C_COMPILER_LAUNCHER=$(SAN_CCACHE)")
# Leaks are findings too; tests/fuzz/lsan.supp lists the libraries' own (not pipescan's).
SAN_ENV := ASAN_OPTIONS=detect_leaks=1:strict_string_checks=1:check_initialization_order=1 \
  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/fuzz/lsan.supp:print_suppressions=0 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
SAN_TOOLS := pipesim gptrain triangulate
space := $(subst ,, )

$(ASAN_BUILD)/CMakeCache.txt:
	cmake -S . -B $(ASAN_BUILD) $(GENERATOR) $(SAN_CMAKE)
ifneq ($(FUZZ_BUILD),$(ASAN_BUILD))
$(FUZZ_BUILD)/CMakeCache.txt:
	cmake -S . -B $(FUZZ_BUILD) $(GENERATOR) $(SAN_CMAKE) -DPIPESCAN_BUILD_TESTS=OFF
endif

test-asan: deps $(ASAN_BUILD)/CMakeCache.txt
	cmake --build $(ASAN_BUILD) -j$(JOBS) --target unit_tests cli_tests
	cd $(ASAN_BUILD) && $(SAN_ENV) ctest -j$(JOBS) --output-on-failure -LE slow -E '_NOT_BUILT$$' $(CTEST_ARGS)

# What `make test` runs under the sanitizers (a few minutes): unit_tests only (no tools, no cli
# suite), in one process, without the slowest numerical suites (ASan makes them 5-10x slower;
# the normal suite runs them, `make test-asan` runs them sanitized).
ASAN_QUICK_SKIP := Defects.*:SimRender.*:Align.*:CheckerboardSim.*:RfidSlam.*:FitcircleRendered.*:Pf.*:\
  CircleFit.*:SimRfid.*:GpPhase.*:Calibrate.*:Undistort.*
test-asan-quick: deps $(ASAN_BUILD)/CMakeCache.txt
	cmake --build $(ASAN_BUILD) -j$(JOBS) --target unit_tests
	$(SAN_ENV) $(ASAN_BUILD)/tests/unit_tests --gtest_brief=1 '--gtest_filter=-$(subst $(space),,$(ASAN_QUICK_SKIP))'

# What `make test` runs under the sanitizers on a cold machine in a few minutes: the readers
# (the code hostile input reaches first) built alone, their unit suites and a fuzz smoke run of
# their targets (tests/fuzz/CMakeLists.txt, PIPESCAN_FUZZ_SMOKE). test-asan and fuzz cover all.
SMOKE_BUILD ?= build-smoke
$(SMOKE_BUILD)/CMakeCache.txt:
	cmake -S . -B $(SMOKE_BUILD) $(GENERATOR) $(SAN_CMAKE) -DPIPESCAN_FUZZ_SMOKE=ON -DPIPESCAN_BUILD_TESTS=OFF
sanitize-smoke: deps $(SMOKE_BUILD)/CMakeCache.txt $(BUILD)/CMakeCache.txt
	cmake --build $(SMOKE_BUILD) -j$(JOBS) --target smoke_unit_tests pipescan_fuzz fuzz_seeds
	cmake --build $(BUILD) -j$(JOBS) --target $(SAN_TOOLS)
	$(SAN_ENV) $(SMOKE_BUILD)/tests/smoke_unit_tests --gtest_brief=1
	$(SAN_ENV) tests/fuzz/run.sh $(SMOKE_BUILD) $(BUILD)/bin $(FUZZ_SMOKE_SECONDS) smoke

# The seed deployments are simulated with the Release build's tools (fast).
fuzz-build: $(FUZZ_BUILD)/CMakeCache.txt $(BUILD)/CMakeCache.txt
	cmake --build $(FUZZ_BUILD) -j$(JOBS) --target pipescan_fuzz fuzz_seeds
	cmake --build $(BUILD) -j$(JOBS) --target $(SAN_TOOLS)

fuzz: deps fuzz-build
	$(SAN_ENV) tests/fuzz/run.sh $(FUZZ_BUILD) $(BUILD)/bin $(FUZZ_SECONDS)

fuzz-smoke: deps fuzz-build
	$(SAN_ENV) tests/fuzz/run.sh $(FUZZ_BUILD) $(BUILD)/bin $(FUZZ_SMOKE_SECONDS) smoke

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(FUZZ_BUILD) $(SMOKE_BUILD)
