# pipescan top-level Makefile. `make demo` and `make test` are the quick start.
BUILD ?= build
JOBS ?= $(shell nproc)
CTEST_ARGS ?=

# Build and run-time libraries (Debian 12 package names).
DEPS_BUILD := cmake g++ make pkg-config git libopencv-dev libpcl-dev libvtk9-dev libeigen3-dev \
  libceres-dev libboost-program-options-dev libopenexr-dev libgtest-dev libbenchmark-dev \
  nlohmann-json3-dev libdeflate-dev
# Peer tools the checks compare against (MeshLab, PCL, OpenEXR, VTK, scikit-learn, Chromium).
# Tests that need one skip with a message when it is absent; CI installs them all.
DEPS_CHECK := meshlab xvfb xauth pcl-tools openexr python3-vtk9 python3-sklearn python3-numpy chromium opencv-doc time

.PHONY: all build deps deps-check test test-fast demo bench clean help
# Prerequisites run one after the other, in the order written (apt before the build).
.NOTPARALLEL:
all: build

help:
	@echo "make deps        install missing Debian build packages (idempotent)"
	@echo "make deps-check  install the peer tools used by the checks (MeshLab, PCL tools, ...)"
	@echo "make / build     Release build into $(BUILD)/"
	@echo "make test        deps + deps-check + build + the whole CTest suite (what CI runs)"
	@echo "make test-fast   build + the suite without the end-to-end tests (ctest -LE slow)"
	@echo "make demo        simulate the lab-445 sample and run the deployment pipeline on it"
	@echo "make bench       benchmarks (see docs/benchmarks.md)"

deps:
	@.ci/install-deps $(DEPS_BUILD)

deps-check:
	@.ci/install-deps $(DEPS_CHECK)

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release

build: $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j$(JOBS)

# Everything the suite uses is installed first (both steps are quick when it is present), so a
# fresh machine runs every check instead of skipping the peer comparisons.
test: deps deps-check build
	cd $(BUILD) && ctest -j$(JOBS) --output-on-failure $(CTEST_ARGS)

test-fast: build
	cd $(BUILD) && ctest -j$(JOBS) --output-on-failure -LE slow $(CTEST_ARGS)

demo: deps build
	@BUILD=$(BUILD) bash pipelines/demo.sh

bench: deps build
	@BUILD=$(BUILD) bash tests/bench/run.sh

clean:
	rm -rf $(BUILD)
