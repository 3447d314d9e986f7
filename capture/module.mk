# SPDX-License-Identifier: MIT
# capture/: libjpeg-turbo (required), libcamera (optional C++ seam), the emulated V4L2 device.

# Included before the top-level "all": keep it the default goal despite the rules below.
.DEFAULT_GOAL := all

TURBOJPEG_PC := $(firstword $(foreach p,libturbojpeg,$(if $(filter yes,$(call have,$(p))),$(p))))
ifeq ($(TURBOJPEG_PC),)
$(error capture: pkg-config cannot find libturbojpeg (Debian: libturbojpeg0-dev; scripts/deps.sh installs it))
endif
CPPFLAGS += $(shell $(PKG_CONFIG) --cflags libturbojpeg)
LDLIBS   += $(shell $(PKG_CONFIG) --libs libturbojpeg)
CONFIG_LINES += turbojpeg=$(shell $(PKG_CONFIG) --modversion libturbojpeg)

WITH_LIBCAMERA ?= auto
# Fuzz builds (clang, -fsanitize=fuzzer-no-link) fuzz parsers only: leave the C++ seam out.
ifneq ($(findstring fuzzer,$(SANITIZE)),)
WITH_LIBCAMERA := no
endif
ifeq ($(WITH_LIBCAMERA)-$(call have,libcamera),yes-no)
$(error WITH_LIBCAMERA=yes but pkg-config cannot find libcamera)
endif
ifeq ($(WITH_LIBCAMERA),auto)
WITH_LIBCAMERA := $(call have,libcamera)
endif
ifeq ($(WITH_LIBCAMERA)-$(wildcard capture/cap_libcamera.cpp),yes-capture/cap_libcamera.cpp)
CPPFLAGS += -DHAVE_LIBCAMERA
CXXFLAGS += $(patsubst -I%,-isystem %,$(shell $(PKG_CONFIG) --cflags libcamera))
# --as-needed: only programs that use the capture sources load libcamera (its static
# initialisers and C++ runtime otherwise ride along in every test; one upset LeakSanitizer
# in a locale test).
LDLIBS   += -Wl,--as-needed $(shell $(PKG_CONFIG) --libs libcamera) -Wl,--no-as-needed
CXX_SRCS += capture/cap_libcamera.cpp
endif
CONFIG_LINES += libcamera=$(WITH_LIBCAMERA)

# The opencv:video.mp4 source (cv::VideoCapture), built when OpenCV is (WITH_OPENCV, which
# tracker/module.mk resolves from auto to yes/no before this file is read).
WITH_OPENCV ?= auto
ifeq ($(WITH_OPENCV),auto)
WITH_OPENCV := $(call have,opencv4)
endif
ifneq ($(findstring fuzzer,$(SANITIZE)),)
WITH_OPENCV := no
endif
ifeq ($(WITH_OPENCV),yes)
CPPFLAGS += -DHAVE_OPENCV_SOURCE
CXXFLAGS += $(patsubst -I%,-isystem %,$(shell $(PKG_CONFIG) --cflags opencv4))
LDLIBS   += -Wl,--as-needed -lopencv_videoio -lopencv_imgproc -lopencv_core -Wl,--no-as-needed
CXX_SRCS += capture/cap_opencv.cpp
endif

# The emulated V4L2 device: a preloaded library, never sanitized (it is loaded into
# sanitized and unsanitized programs alike, and into real clients such as v4l2-ctl).
EMU_SO := $(BUILD)/tests/emu/libv4l2emu.so
TEST_EXTRA += $(EMU_SO)
$(EMU_SO): $(wildcard tests/emu/*.c tests/emu/*.h)
	@mkdir -p $(dir $@)
	$(CC) -std=c11 -O2 -g -fPIC -shared -Wall -Wextra -Werror -D_GNU_SOURCE -I. \
		-o $@ $(filter %.c,$^) $(shell $(PKG_CONFIG) --cflags --libs libturbojpeg) -ldl -lpthread
