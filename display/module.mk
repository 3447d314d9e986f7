# SPDX-License-Identifier: MIT
# display/: GLFW (window), EGL (surfaceless offscreen), OpenGL through glvnd, libpng,
# FreeType. All required: the preview is worth little without any one of them, and every
# one is a small Debian package (scripts/deps.d/display.txt).

.DEFAULT_GOAL := all

DISPLAY_PCS := glfw3 egl opengl libpng freetype2
DISPLAY_MISSING := $(strip $(foreach p,$(DISPLAY_PCS),$(if $(filter yes,$(call have,$(p))),,$(p))))
ifneq ($(DISPLAY_MISSING),)
$(error display: pkg-config cannot find $(DISPLAY_MISSING) (scripts/deps.sh installs them))
endif
CPPFLAGS += $(shell $(PKG_CONFIG) --cflags $(DISPLAY_PCS))
LDLIBS   += $(shell $(PKG_CONFIG) --libs $(DISPLAY_PCS))
CONFIG_LINES += glfw3=$(shell $(PKG_CONFIG) --modversion glfw3)
