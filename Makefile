# SPDX-License-Identifier: MIT
# The capture appliance: one Makefile for every module, its tests, fuzzers and benchmarks.
#
#   make                 libraries and tools (build/)
#   make test            every test, ending on "tests: N passed, N failed, N skipped"
#   make test SANITIZE=address,undefined   the same under ASan+UBSan (build-san/)
#   make fuzz            libFuzzer targets (clang), FUZZ_TIME=seconds each
#   make bench           benchmark programs (build/bench/)
#   make run             the main job on the bundled default
#   make config          what optional libraries were found
#
# A module is a top-level folder listed in MODULE_ORDER; its *.c files form
# build/lib<module>.a. A module may add flags, libraries and optional parts in
# <module>/module.mk (pkg-config detection as in STYLE.md section 7).

CC        ?= cc
CXX       ?= c++
PKG_CONFIG ?= pkg-config
SANITIZE  ?=
OPT       ?= -O2
BUILD     ?= build$(if $(SANITIZE),-san)

WARN      := -Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Werror
CFLAGS    ?= $(OPT) -g
CFLAGS    += -std=c11 $(WARN) -MMD -MP $(EXTRA_CFLAGS)
CXXFLAGS  ?= $(OPT) -g
CXXFLAGS  += -std=c++17 -Wall -Wextra -Werror -MMD -MP
CPPFLAGS  += -I. -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE
LDLIBS    += -lm -lpthread

ifneq ($(SANITIZE),)
SANFLAGS  := -fsanitize=$(SANITIZE) -fno-omit-frame-pointer -fno-sanitize-recover=undefined
CFLAGS    += $(SANFLAGS)
CXXFLAGS  += $(SANFLAGS)
LDFLAGS   += $(SANFLAGS)
endif

have = $(shell $(PKG_CONFIG) --exists $(1) && echo yes || echo no)

# Link order: a module before the modules it depends on.
MODULE_ORDER := texture display skeleton_solve tracker render capture motion common
MODULES      := $(foreach m,$(MODULE_ORDER),$(if $(wildcard $(m)/*.c $(m)/*.cpp),$(m)))
CXX_SRCS     :=
CONFIG_LINES :=

-include $(wildcard $(addsuffix /module.mk,$(MODULES) cli daemon tests))

# Sources of a module: its C files, less any the module.mk excluded, plus its C++ seams.
mod_srcs = $(filter-out $(EXCLUDE_SRCS),$(wildcard $(1)/*.c)) $(filter $(1)/%,$(CXX_SRCS))
mod_objs = $(patsubst %.c,$(BUILD)/%.o,$(patsubst %.cpp,$(BUILD)/%.o,$(call mod_srcs,$(1))))
LIBS     := $(foreach m,$(MODULES),$(BUILD)/lib$(m).a)
LINK      = $(if $(CXX_SRCS),$(CXX),$(CC))

CLI_SRCS  := $(wildcard cli/*.c)
CLI_OBJS  := $(patsubst %.c,$(BUILD)/%.o,$(CLI_SRCS))
TOOLS     := $(BUILD)/mocap $(EXTRA_TOOLS)

UNIT_SRCS := $(wildcard tests/unit/test_*.c)
UNIT_BINS := $(patsubst tests/unit/%.c,$(BUILD)/tests/%,$(UNIT_SRCS))
TEST_HELPER_SRCS := $(wildcard tests/lib/*.c)
TEST_HELPER_OBJS := $(patsubst %.c,$(BUILD)/%.o,$(TEST_HELPER_SRCS))

BENCH_SRCS := $(wildcard bench/*.c)
BENCH_HELPER_OBJS := $(patsubst %.c,$(BUILD)/%.o,$(wildcard bench/lib/*.c))
BENCH_BINS := $(patsubst bench/%.c,$(BUILD)/bench/%,$(BENCH_SRCS))

.SECONDARY:
.PHONY: all test bench fuzz fuzz-bins run config clean fixtures-update
all: $(LIBS) $(TOOLS)

$(BUILD)/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/%.o: %.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c $< -o $@

define module_lib
$(BUILD)/lib$(1).a: $(call mod_objs,$(1))
	@mkdir -p $$(dir $$@)
	rm -f $$@ && $$(AR) rcs $$@ $$^
endef
$(foreach m,$(MODULES),$(eval $(call module_lib,$(m))))

$(BUILD)/mocap: $(CLI_OBJS) $(LIBS)
	$(LINK) $(LDFLAGS) -o $@ $(CLI_OBJS) $(LIBS) $(LDLIBS)

$(BUILD)/tests/%: tests/unit/%.c $(TEST_HELPER_OBJS) $(LIBS)
	@mkdir -p $(dir $@)
	$(LINK) $(CPPFLAGS) $(CFLAGS) $(LDFLAGS) -o $@ -x c $< -x none $(TEST_HELPER_OBJS) $(LIBS) $(LDLIBS)

$(BUILD)/bench/%: bench/%.c $(BENCH_HELPER_OBJS) $(LIBS)
	@mkdir -p $(dir $@)
	$(LINK) $(CPPFLAGS) $(CFLAGS) $(LDFLAGS) -o $@ -x c $< -x none $(BENCH_HELPER_OBJS) $(LIBS) $(LDLIBS)

test: all $(UNIT_BINS) $(TEST_EXTRA)
	@BUILD=$(BUILD) SANITIZE=$(SANITIZE) tests/run.sh $(BUILD)

bench: $(BENCH_BINS)

run: all
	@scripts/run.sh $(BUILD)

# libFuzzer needs clang; its own build tree so every object carries the fuzzer's coverage.
FUZZ_SRCS := $(wildcard tests/fuzz/fuzz_*.c)
FUZZ_BINS := $(patsubst tests/fuzz/%.c,$(BUILD)/fuzz/%,$(FUZZ_SRCS))
FUZZ_TIME ?= 60
fuzz:
	$(MAKE) BUILD=build-fuzz CC=clang CXX=clang++ WITH_OPENCV=no WITH_LIBCAMERA=no \
		SANITIZE=fuzzer-no-link,address,undefined fuzz-bins
	scripts/fuzz.sh build-fuzz $(FUZZ_TIME)
fuzz-bins: $(FUZZ_BINS)

$(BUILD)/fuzz/%: tests/fuzz/%.c $(LIBS)
	@mkdir -p $(dir $@)
	$(LINK) $(CPPFLAGS) $(CFLAGS) -fsanitize=fuzzer -o $@ -x c $< -x none $(LIBS) $(LDLIBS)

config:
	@echo "modules: $(MODULES)"
	@printf '%s\n' $(CONFIG_LINES)

clean:
	rm -rf build build-san build-fuzz

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
