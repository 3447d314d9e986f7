# SPDX-License-Identifier: MIT
# tracker/: -O3 with reassociation for its float kernels; OpenCV as an optional benchmark seam.

# The per-pixel loops are sums over rows; letting the compiler reorder them (and drop errno
# and trap semantics, which the kernels never rely on) is what lets them vectorize.
$(BUILD)/tracker/%.o: CFLAGS += -O3 -fno-math-errno -fno-trapping-math -fassociative-math -fno-signed-zeros

# OpenCV (Debian libopencv-dev) is used only by bench/affine_bench, as the reference to beat.
WITH_OPENCV ?= auto
ifeq ($(WITH_OPENCV)-$(call have,opencv4),yes-no)
$(error WITH_OPENCV=yes but pkg-config cannot find opencv4 (Debian: libopencv-dev; see docs/tracker.md))
endif
ifeq ($(WITH_OPENCV),auto)
WITH_OPENCV := $(call have,opencv4)
endif
ifeq ($(WITH_OPENCV),yes)
# -isystem: warnings inside OpenCV's headers are not ours to fix (-Werror).
CXXFLAGS += $(patsubst -I%,-isystem %,$(shell $(PKG_CONFIG) --cflags opencv4))
CXX_SRCS += tracker/trk_cv.cpp
EXCLUDE_SRCS += tracker/trk_cv_none.c
# Only the benchmark links OpenCV, so tests and tools do not load it.
$(BUILD)/bench/affine_bench: LDLIBS += $(shell $(PKG_CONFIG) --libs opencv4)
endif
CONFIG_LINES += opencv=$(WITH_OPENCV)
