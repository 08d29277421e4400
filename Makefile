# sgmgrasp — top-level Makefile. `make help` lists the targets.
#
# Every target that builds or runs installs what is missing first (`deps`):
# the Debian packages and the pinned Python virtual environment in .venv.

SHELL := /bin/bash
.DEFAULT_GOAL := all

V ?= 0
Q := $(if $(filter 1,$(V)),,@)

PREFIX ?= /usr/local
DESTDIR ?=
LIBDIR ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include
PKGCONFIGDIR ?= $(LIBDIR)/pkgconfig

CC ?= cc
CXX ?= g++
PYTHON ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

VERSION := $(shell sed -n 's/^\#define SGG_VERSION_STRING "\(.*\)"/\1/p' libsgmgrasp/include/sgmgrasp.h)
MAJOR := $(firstword $(subst ., ,$(VERSION)))

DEB_PACKAGES := libembree-dev libode-dev libassimp-dev libopencv-dev libeigen3-dev \
                libgtest-dev pkg-config python3-venv
# Tools that only `make test` runs (the Go consumer, abidiff): `deps-system` installs them with
# the rest, but a build that may not install (DEPS_INSTALL=0, `pip install .`) does not need them.
DEB_TEST_PACKAGES := golang-go abigail-tools

# Flags of the installed packages. They must not be computed when make parses this file: on a
# fresh machine the packages arrive only with `deps-system`, which runs later. So each is
# evaluated on first use (inside a recipe, after the order-only `deps-system` prerequisite that
# every compile and link rule carries) and cached from then on.
lazy = $(eval $(1) := $$(shell $(2)))$($(1))
# Embree 3 ships no pkg-config file on Debian; fall back to plain -lembree3.
PKG_CFLAGS = $(call lazy,PKG_CFLAGS,pkg-config --cflags ode assimp opencv4 eigen3 2>/dev/null)
PKG_LIBS = $(call lazy,PKG_LIBS,pkg-config --libs embree3 2>/dev/null || echo -lembree3; \
             pkg-config --libs ode assimp 2>/dev/null; echo -lopencv_calib3d -lopencv_imgproc -lopencv_core)
OPENCV_LIBS = $(call lazy,OPENCV_LIBS,pkg-config --libs opencv4 2>/dev/null)

BUILD ?= build
OPT ?= -O3
SAN ?=
CXXFLAGS ?= $(OPT) -g -march=x86-64-v2
WARN := -Wall -Wextra -Wno-unused-parameter
# -ffp-contract=off: no fused multiply-add contraction, even where CXXFLAGS allow FMA
# instructions, so the library's own geometry gives the same bits however it is built.
ALL_CXXFLAGS = -std=c++17 -fPIC -fvisibility=hidden -fvisibility-inlines-hidden -ffp-contract=off $(WARN) $(SAN) \
                $(CXXFLAGS) -Ilibsgmgrasp/include -Ilibsgmgrasp/src $(PKG_CFLAGS)
ALL_LDFLAGS := $(SAN) $(LDFLAGS)

# The ABI glue at src/'s top and one folder per stage (core, scene, render, stereo, annotate);
# each object goes to the same folder under $(BUILD)/obj.
LIB_SRC := $(sort $(wildcard libsgmgrasp/src/*.cpp libsgmgrasp/src/*/*.cpp))
LIB_OBJ := $(patsubst libsgmgrasp/src/%.cpp,$(BUILD)/obj/%.o,$(LIB_SRC))
TEST_SRC := $(sort $(wildcard tests/c/test_*.cpp))
TEST_BIN := $(patsubst tests/c/%.cpp,$(BUILD)/tests/%,$(TEST_SRC))
BENCH_SRC := $(sort $(wildcard benchmarks/bench_*.cpp))
BENCH_BIN := $(patsubst benchmarks/%.cpp,$(BUILD)/bench/%,$(BENCH_SRC))

SONAME := libsgmgrasp.so.$(MAJOR)
SHARED := $(BUILD)/libsgmgrasp.so.$(VERSION)
INTERNAL := $(BUILD)/libsgmgrasp_internal.a
PCFILE := $(BUILD)/uninstalled/sgmgrasp.pc
CFFI_STAMP := pybind/sgmgrasp/.built

.PHONY: all deps deps-system deps-python lib pybind test test-c test-python test-abi test-go \
        test-sanitize test-tsan test-c-san test-c-tsan test-all check bench run preview install uninstall clean distclean help test-abidiff \
        wheel test-packaging test-fuzz-long test-sanitize-abi

## all: build the library and the Python binding (default)
all: lib pybind

## deps: install missing Debian packages, the pinned Python venv, and the project into it (pip -e)
deps: deps-system deps-python

# DEPS_INSTALL=0 (what `pip install .` passes, see setup.py): report missing packages, install none.
DEPS_INSTALL ?= 1

deps-system:
	$(Q)missing=""; for p in $(DEB_PACKAGES) $(if $(filter 0,$(DEPS_INSTALL)),,$(DEB_TEST_PACKAGES)); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ] && [ "$(DEPS_INSTALL)" = 0 ]; then \
	  echo "missing Debian packages:$$missing (install them, or run \`make deps-system\`)" >&2; exit 1; \
	fi; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing >/dev/null; \
	fi

# The pinned venv, and the project installed into it in editable mode (the pybind stamp's recipe):
# sgmgrasp and torch_data import from this tree without PYTHONPATH, edits seen at once.
deps-python: $(VENV)/.requirements-installed $(CFFI_STAMP)

$(VENV)/.requirements-installed: requirements.txt
	$(Q)[ -x $(VPY) ] || $(PYTHON) -m venv $(VENV)
	$(Q)$(VPY) -m pip install -q --disable-pip-version-check -r requirements.txt
	$(Q)touch $@

## lib: build/libsgmgrasp.so (+ the static internal archive for tests, and sgmgrasp.pc)
lib: deps-system $(SHARED) $(INTERNAL) $(PCFILE)

# Each object depends on the headers it includes (-MMD writes them to a .d file beside it, -MP
# keeps a deleted header from breaking the build) and on this Makefile (its flags).
$(BUILD)/obj/%.o: libsgmgrasp/src/%.cpp libsgmgrasp/include/sgmgrasp.h Makefile | deps-system
	@mkdir -p $(@D)
	@echo "  CXX $<"
	$(Q)$(CXX) $(ALL_CXXFLAGS) -MMD -MP -c $< -o $@

-include $(LIB_OBJ:.o=.d)

$(SHARED): $(LIB_OBJ) libsgmgrasp/exports.map | deps-system
	@echo "  LD  $@"
	$(Q)$(CXX) -shared $(ALL_LDFLAGS) -Wl,-soname,$(SONAME) -Wl,--version-script=libsgmgrasp/exports.map \
	  -o $@ $(LIB_OBJ) $(PKG_LIBS) -pthread
	$(Q)ln -sf $(notdir $@) $(BUILD)/$(SONAME)
	$(Q)ln -sf $(SONAME) $(BUILD)/libsgmgrasp.so

$(INTERNAL): $(LIB_OBJ)
	$(Q)rm -f $@ && ar rcs $@ $^

# sgmgrasp.pc from its template: $(call write_pc,PREFIX,LIBDIR,INCLUDEDIR,OUT). The installed
# one is written by `install` itself, so it carries the prefix and libdir of that call; the
# uninstalled one points into this tree (the C and Go consumer tests link through it).
write_pc = sed -e 's|@PREFIX@|$(1)|' -e 's|@LIBDIR@|$(2)|' -e 's|@INCLUDEDIR@|$(3)|' \
  -e 's|@VERSION@|$(VERSION)|' libsgmgrasp/sgmgrasp.pc.in > $(4)

$(PCFILE): libsgmgrasp/sgmgrasp.pc.in libsgmgrasp/include/sgmgrasp.h
	$(Q)mkdir -p $(@D)
	$(Q)$(call write_pc,$(CURDIR),$(CURDIR)/$(BUILD),$(CURDIR)/libsgmgrasp/include,$@)

## pybind: build the cffi extension (API mode, out-of-line) into pybind/sgmgrasp: `pip install -e .`
pybind: deps $(CFFI_STAMP)

# pip runs setup.py: `make lib`, the extension from build_sgmgrasp.py, and a copy of $(SONAME)
# beside it. Everything `lib` makes is a prerequisite here, so that inner make has nothing left
# to do (never two makes writing one file under -j). --no-deps: the pins of requirements.txt are
# already there. The build requirements (pyproject.toml) come from the venv when it has them,
# else pip fetches them.
$(CFFI_STAMP): $(VENV)/.requirements-installed $(SHARED) $(INTERNAL) $(PCFILE) pybind/build_sgmgrasp.py \
               setup.py pyproject.toml libsgmgrasp/include/sgmgrasp.h
	@echo "  PIP -e . (cffi extension into pybind/sgmgrasp)"
	$(Q)isolation=--no-build-isolation; $(VPY) -c "import cffi, setuptools as s; \
	  assert int(s.__version__.split('.')[0]) >= 64" 2>/dev/null || isolation=; \
	  $(VPY) -m pip install -q --disable-pip-version-check --no-deps $$isolation -e . >/dev/null
	$(Q)touch $@

$(BUILD)/tests/%: tests/c/%.cpp $(wildcard tests/c/*.hpp tests/c/*.h) $(INTERNAL) | deps-system
	@mkdir -p $(@D)
	@echo "  TEST $@"
	$(Q)$(CXX) $(ALL_CXXFLAGS) -Itests/c $< -o $@ $(INTERNAL) $(PKG_LIBS) -lgtest -lgtest_main -pthread $(ALL_LDFLAGS)

$(BUILD)/bench/%: benchmarks/%.cpp $(wildcard tests/c/*.hpp tests/c/*.h) $(INTERNAL) | deps-system
	@mkdir -p $(@D)
	@echo "  BENCH $@"
	$(Q)$(CXX) $(ALL_CXXFLAGS) $< -o $@ $(INTERNAL) $(PKG_LIBS) $(OPENCV_LIBS) -pthread $(ALL_LDFLAGS)

## test: C++ stage tests, the C ABI checks (pure C, C99 header, exports, Go), and pytest
test: deps lib pybind test-c test-abi test-python

test-c: $(TEST_BIN)
	$(Q)for t in $(TEST_BIN); do echo "== $$t"; $$t --gtest_brief=1 || exit 1; done

## test-abi: header as C99, a pure C consumer via pkg-config, exported symbols, the 0.1.0 call
## of sgg_config_init, abidiff against the release's ABI dump, a Go (cgo) consumer
test-abi: lib
	$(Q)mkdir -p $(BUILD)/abi
	$(Q)$(CC) -std=c99 -pedantic -Wall -Wextra -Werror -Ilibsgmgrasp/include -c tests/c/api_c99.c -o $(BUILD)/abi/api_c99.o
	$(Q)PKG_CONFIG_PATH=$(BUILD)/uninstalled $(CC) -std=c99 -Wall -Wextra -Werror tests/c/test_api.c \
	  $$(PKG_CONFIG_PATH=$(BUILD)/uninstalled pkg-config --cflags --libs sgmgrasp) \
	  -Wl,-rpath,$(CURDIR)/$(BUILD) -o $(BUILD)/abi/test_api
	$(Q)$(BUILD)/abi/test_api
	$(Q)bad=$$(nm -D --defined-only $(SHARED) | awk '{print $$3}' | grep -v '^sgg_' | grep -v '^_' || true); \
	  if [ -n "$$bad" ]; then echo "non-API symbols exported: $$bad"; exit 1; fi; \
	  echo "exports: only sgg_* symbols ($$(nm -D --defined-only $(SHARED) | grep -c ' sgg_'))"
	$(Q)readelf -d $(SHARED) | grep -q "SONAME.*\[$(SONAME)\]" && echo "SONAME $(SONAME)"
	$(Q)$(CC) -std=c99 -Wall -Wextra -Werror -Ilibsgmgrasp/include tests/c/test_config_init_symbol.c \
	  -L$(BUILD) -lsgmgrasp -ldl -Wl,-rpath,$(CURDIR)/$(BUILD) -o $(BUILD)/abi/test_config_init_symbol
	$(Q)nm -D --undefined-only $(BUILD)/abi/test_config_init_symbol | grep -qw sgg_config_init || \
	  { echo "test_config_init_symbol does not call the function sgg_config_init (the macro expanded)"; exit 1; }
	$(Q)$(BUILD)/abi/test_config_init_symbol $(CURDIR)/$(BUILD)/$(SONAME)
	$(Q)$(MAKE) --no-print-directory test-abidiff
	$(Q)$(MAKE) --no-print-directory test-go

# The ABI of the last release under this SONAME (0.1.0), written by abidw: see tests/abi/README.md.
ABI_DUMP := tests/abi/libsgmgrasp.so.$(MAJOR).abi
ABIDIFF_FLAGS := --no-added-syms --exported-interfaces-only --headers-dir2 libsgmgrasp/include \
                 --suppressions tests/abi/sgg_config.suppr

## test-abidiff: abidiff of the library against tests/abi's dump: a removed or changed symbol, type or layout fails
test-abidiff: lib
	$(Q)mkdir -p $(BUILD)/abi
	$(Q)abidiff $(ABIDIFF_FLAGS) $(ABI_DUMP) $(SHARED) > $(BUILD)/abi/abidiff.txt; rc=$$?; \
	  if [ $$rc != 0 ]; then cat $(BUILD)/abi/abidiff.txt; \
	    echo "abidiff: exit $$rc: the ABI of $(SONAME) differs from $(ABI_DUMP) (a compatible addition is not reported;"; \
	    echo "a change that breaks old callers needs a new SONAME, see tests/abi/README.md)"; exit 1; fi; \
	  echo "abidiff: compatible with $(ABI_DUMP)"

# Go's build cache does not see a change of sgmgrasp.h (`go help cache`: changes in C code outside
# the package are not detected), so a stale cgo object would keep an older header's struct sizes
# and the library would write past the Go-allocated structs; the header's hash in CGO_CFLAGS makes a
# changed header a new build. The test binary runs under a timeout that sends SIGQUIT: a hang
# prints every goroutine's stack (GOTRACEBACK=all) and fails. GO=/usr/lib/go-1.19/bin/go tests
# with Debian's Go.
GO ?= go
GO_TEST_BIN = $(CURDIR)/$(BUILD)/go/sgmgrasp.test

## test-go: the Go (cgo) consumer of the C ABI, through pkg-config
test-go: lib
	$(Q)command -v $(GO) >/dev/null || { echo "test-go: $(GO) not found (make deps-system installs golang-go)"; exit 1; }
	$(Q)mkdir -p $(BUILD)/go
	$(Q)cd tests/go && PKG_CONFIG_PATH=$(CURDIR)/$(BUILD)/uninstalled CGO_ENABLED=1 \
	  CGO_CFLAGS="-g -O2 -DSGMGRASP_H_SHA256=$$(sha256sum < $(CURDIR)/libsgmgrasp/include/sgmgrasp.h | cut -c1-64)" \
	  CGO_LDFLAGS="-Wl,-rpath,$(CURDIR)/$(BUILD)" GOFLAGS=-mod=mod GOTOOLCHAIN=local $(GO) test -c -o $(GO_TEST_BIN) .
	$(Q)cd tests/go && GOTRACEBACK=all timeout -s QUIT -k 10 150 $(GO_TEST_BIN) -test.count=1 -test.timeout=120s; \
	  rc=$$?; if [ $$rc = 124 ] || [ $$rc = 137 ]; then echo "test-go: no result in 150 s (the goroutine stacks above)"; fi; \
	  [ $$rc = 0 ] && echo "ok  Go consumer ($$($(GO) version | cut -d' ' -f3))"; exit $$rc

test-python: pybind
	$(Q)$(VPY) -m pytest -q tests/python

## test-packaging: the wheel in a fresh venv outside the tree, the console commands, pip -e (in test-python)
test-packaging: pybind
	$(Q)$(VPY) -m pytest -q tests/python/test_packaging.py

## wheel: dist/sgmgrasp-<version>-cp310-abi3-linux_x86_64.whl (as `python -m build --wheel`)
wheel: deps
	$(Q)$(VPY) -m pip wheel -q --disable-pip-version-check --no-deps -w dist .
	$(Q)ls dist/sgmgrasp-$(VERSION)-*.whl

## test-sanitize: rebuild the C++ tests with ASan+UBSan in $(BUILD)/asan and run them
test-sanitize: deps-system
	$(Q)$(MAKE) --no-print-directory BUILD=$(BUILD)/asan OPT=-O1 \
	  SAN="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" test-c-san

# The fork-while-generating test runs in `make test` and `make test-tsan`, not here: GCC 12's ASan
# allocator is not fork-safe while another thread allocates (a child can inherit one of its
# size-class locks held, and hangs in its first allocation), which glibc's malloc is.
ASAN_SKIP := test_threads:-Threads.AChildForked*
test-c-san: $(TEST_BIN)
	$(Q)for t in $(TEST_BIN); do filter=; for skip in $(ASAN_SKIP); do \
	    case $$t in */$${skip%%:*}) filter="--gtest_filter=$${skip#*:}";; esac; done; \
	  echo "== $$t (asan+ubsan) $$filter"; \
	  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 $$t --gtest_brief=1 $$filter || exit 1; done

## test-tsan: rebuild the tests that use threads (the pool, two contexts on two threads and a
## fork while generating through the C ABI, the pipeline's thread counts and batches) with
## ThreadSanitizer in $(BUILD)/tsan and run them
# Each test binary and its gtest filter (all of it where none is given).
TSAN_TESTS := test_parallel test_threads test_pipeline:Pipeline.SameSeed*:Pipeline.Batch*:Pipeline.Skipping*:Pipeline.Dropping*
# die_after_fork=0: the fork tests start threads in a child of a threaded parent, which the
# library supports (core/process_local.hpp); tsan.supp: races inside the libraries that are
# not built with TSan (Embree, TBB, OpenCV, ODE), each entry says why.
TSAN_OPTIONS_RUN := halt_on_error=1 die_after_fork=0 second_deadlock_stack=1 suppressions=$(CURDIR)/tests/c/tsan.supp
test-tsan: deps-system
	$(Q)$(MAKE) --no-print-directory BUILD=$(BUILD)/tsan OPT=-O1 SAN="-fsanitize=thread -fno-omit-frame-pointer" test-c-tsan

test-c-tsan: $(foreach t,$(TSAN_TESTS),$(BUILD)/tests/$(firstword $(subst :, ,$(t))))
	$(Q)for spec in $(TSAN_TESTS); do t=$(BUILD)/tests/$${spec%%:*}; filter=; \
	  case $$spec in *:*) filter="--gtest_filter=$${spec#*:}";; esac; echo "== $$t (tsan) $$filter"; \
	  TSAN_OPTIONS="$(TSAN_OPTIONS_RUN)" $$t --gtest_brief=1 $$filter || exit 1; done

## test-fuzz-long: the fuzz target at its long size (4000 configs, 1500 corrupt meshes, ~3 min)
test-fuzz-long: pybind
	$(Q)$(VPY) tests/fuzz/fuzz_sgmgrasp.py --long --seed $${SGMGRASP_FUZZ_SEED:-$$(date +%j)}

## test-sanitize-abi: the pure C consumer and the fuzz target against an ASan+UBSan build of the library
ASAN_FLAGS := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
test-sanitize-abi: deps-system
	$(Q)$(MAKE) --no-print-directory BUILD=build/asan OPT=-O1 SAN="$(ASAN_FLAGS)" build/asan/libsgmgrasp.so.$(VERSION)
	$(Q)ln -sf libsgmgrasp.so.$(VERSION) build/asan/$(SONAME)
	$(Q)mkdir -p build/asan/abi
	$(Q)$(CC) -std=c99 -Wall -Wextra -Werror $(ASAN_FLAGS) -Ilibsgmgrasp/include tests/c/test_api.c \
	  -Lbuild/asan -lsgmgrasp -lm -Wl,-rpath,$(CURDIR)/build/asan -o build/asan/abi/test_api
	$(Q)ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 build/asan/abi/test_api
	$(Q)LD_LIBRARY_PATH=$(CURDIR)/build/asan LD_PRELOAD="$$($(CXX) -print-file-name=libasan.so) $$($(CXX) -print-file-name=libubsan.so)" \
	  ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=print_stacktrace=1 \
	  $(VPY) tests/fuzz/fuzz_sgmgrasp.py --configs 300 --meshes 300 --generate-every 10 --timeout 600

## test-all: test plus the long fuzz run and the sanitizer runs
test-all: test test-fuzz-long test-sanitize test-tsan test-sanitize-abi

## bench: per-stage benchmarks (not part of test)
bench: lib pybind $(BENCH_BIN)
	$(Q)for b in $(BENCH_BIN); do echo "== $$b"; $$b || exit 1; done

## preview: write out/preview.png of a few seeded samples and print per-stage timings
preview: pybind
	$(Q)$(VPY) -m sgmgrasp.preview --out out/preview.png

## run: the main job: GG-CNN trained on the stream (CPU recipe, ~14 min on 2 cores), held-out IoU on
## held-out families and on outside shapes (torch_data/outside.py), pictures
run: preview
	$(Q)$(VPY) -m torch_data.train --recipe cpu --steps 1500 --eval-every 250 --val-samples 200 \
	  --workers 2 --out out/train --outside-scenes 500

## install: install the library, header and pkg-config file under $(DESTDIR)$(PREFIX)
install: lib
	install -d -m 755 "$(DESTDIR)$(LIBDIR)" "$(DESTDIR)$(INCLUDEDIR)" "$(DESTDIR)$(PKGCONFIGDIR)"
	install -m 755 $(SHARED) "$(DESTDIR)$(LIBDIR)/"
	ln -sf libsgmgrasp.so.$(VERSION) "$(DESTDIR)$(LIBDIR)/$(SONAME)"
	ln -sf $(SONAME) "$(DESTDIR)$(LIBDIR)/libsgmgrasp.so"
	install -m 644 libsgmgrasp/include/sgmgrasp.h "$(DESTDIR)$(INCLUDEDIR)/"
	$(call write_pc,$(PREFIX),$(LIBDIR),$(INCLUDEDIR),"$(DESTDIR)$(PKGCONFIGDIR)/sgmgrasp.pc")
	chmod 644 "$(DESTDIR)$(PKGCONFIGDIR)/sgmgrasp.pc"

## uninstall: remove what install put there
uninstall:
	rm -f "$(DESTDIR)$(LIBDIR)/libsgmgrasp.so.$(VERSION)" "$(DESTDIR)$(LIBDIR)/$(SONAME)" \
	  "$(DESTDIR)$(LIBDIR)/libsgmgrasp.so" "$(DESTDIR)$(INCLUDEDIR)/sgmgrasp.h" "$(DESTDIR)$(PKGCONFIGDIR)/sgmgrasp.pc"

## clean: remove build outputs
clean:
	rm -rf $(BUILD) pybind/sgmgrasp/_sgmgrasp_cffi* pybind/sgmgrasp/libsgmgrasp.so* $(CFFI_STAMP) pybind/build \
	  sgmgrasp.egg-info dist

## distclean: clean, and remove the virtual environment and outputs
distclean: clean
	rm -rf $(VENV) out

## help: list the targets
help:
	@sed -n 's/^## //p' $(MAKEFILE_LIST)
