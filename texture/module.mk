# SPDX-License-Identifier: MIT
# texture/: cairo draws the PNG figures of --plot (the SVGs are written as text), with
# fontconfig (which cairo's text uses) released after plotting. Required: a run's figures
# are how people judge it, and libcairo2-dev (pulling libfontconfig-dev) is one small
# Debian package (scripts/deps.d/texture.txt).

TEXTURE_PCS := cairo fontconfig
ifneq ($(call have,$(TEXTURE_PCS)),yes)
$(error texture: pkg-config cannot find cairo/fontconfig (scripts/deps.sh installs libcairo2-dev))
endif
CPPFLAGS += $(shell $(PKG_CONFIG) --cflags $(TEXTURE_PCS))
LDLIBS   += $(shell $(PKG_CONFIG) --libs $(TEXTURE_PCS))
CONFIG_LINES += cairo=$(shell $(PKG_CONFIG) --modversion cairo)
