# SPDX-License-Identifier: MIT
# texture/: cairo draws the PNG figures of --plot (the SVGs are written as text). Required:
# a run's figures are how people judge it, and cairo is one small Debian package
# (scripts/deps.d/texture.txt).

TEXTURE_PCS := cairo
ifneq ($(call have,$(TEXTURE_PCS)),yes)
$(error texture: pkg-config cannot find cairo (scripts/deps.sh installs libcairo2-dev))
endif
CPPFLAGS += $(shell $(PKG_CONFIG) --cflags $(TEXTURE_PCS))
LDLIBS   += $(shell $(PKG_CONFIG) --libs $(TEXTURE_PCS))
CONFIG_LINES += cairo=$(shell $(PKG_CONFIG) --modversion cairo)
