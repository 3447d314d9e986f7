# SPDX-License-Identifier: MIT
# daemon/: mocapd and mocapctl (programs, not a library), the default sketch, make install.
# Debian: libinih-dev (configuration), libsystemd-dev (sd_notify, socket activation).

ifeq ($(call have,inih),no)
$(error daemon: pkg-config cannot find inih (Debian: libinih-dev; scripts/deps.sh installs it))
endif
ifeq ($(call have,libsystemd),no)
$(error daemon: pkg-config cannot find libsystemd (Debian: libsystemd-dev; scripts/deps.sh installs it))
endif

PREFIX     ?= /usr/local
DESTDIR    ?=
DATADIR    ?= $(PREFIX)/share/mocap
SYSCONFDIR ?= /etc
UNITDIR    ?= /lib/systemd/system
UDEVDIR    ?= /lib/udev/rules.d

DAEMON_LIBS   := $(foreach m,$(MODULES),$(BUILD)/lib$(m).a)
MOCAPD_OBJS   := $(patsubst %.c,$(BUILD)/%.o,$(filter-out daemon/mocapctl.c,$(wildcard daemon/*.c)))
# snprintf truncating an absurdly long path is safe here and checked where it matters.
DAEMON_CFLAGS := $(if $(findstring clang,$(CC)),,-Wno-format-truncation) -D_GNU_SOURCE -DMOCAPD_DATADIR='"$(DATADIR)"' $(shell $(PKG_CONFIG) --cflags inih libsystemd)
DAEMON_LDLIBS := $(shell $(PKG_CONFIG) --libs inih libsystemd)
EXTRA_TOOLS   += $(BUILD)/mocapd $(BUILD)/mocapctl $(BUILD)/default_sketch.bvh
CONFIG_LINES  += inih=$(shell $(PKG_CONFIG) --modversion inih) libsystemd=$(shell $(PKG_CONFIG) --modversion libsystemd)

$(BUILD)/daemon/%.o: daemon/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(DAEMON_CFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/mocapd: $(MOCAPD_OBJS) $(DAEMON_LIBS)
	$(LINK) $(LDFLAGS) -o $@ $(MOCAPD_OBJS) $(DAEMON_LIBS) $(LDLIBS) $(DAEMON_LDLIBS)

$(BUILD)/mocapctl: $(BUILD)/daemon/mocapctl.o
	$(CC) $(LDFLAGS) -o $@ $^

# The shipped sketch is built from its keys by the tool animators use too.
$(BUILD)/default_sketch.bvh: data/default_sketch.keys data/cmu_skeleton.bvh $(BUILD)/mocap
	$(BUILD)/mocap sketch data/default_sketch.keys -o $@

.PHONY: install
install: $(BUILD)/mocap $(BUILD)/mocapd $(BUILD)/mocapctl $(BUILD)/default_sketch.bvh
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(DATADIR) $(DESTDIR)$(UNITDIR) \
		$(DESTDIR)$(UDEVDIR) $(DESTDIR)$(SYSCONFDIR) $(DESTDIR)/usr/lib/sysusers.d \
		$(DESTDIR)/usr/lib/tmpfiles.d
	install -m 0755 $(BUILD)/mocap $(BUILD)/mocapd $(BUILD)/mocapctl $(DESTDIR)$(PREFIX)/bin/
	install -m 0644 $(BUILD)/default_sketch.bvh data/default_sketch.keys data/cmu_skeleton.bvh \
		$(DESTDIR)$(DATADIR)/
	install -m 0644 tests/fixtures/walk_cmu07_320x240.y4m.xz $(DESTDIR)$(DATADIR)/fixture.y4m.xz
	install -m 0644 tests/fixtures/walk_cmu07_320x240.truth.json $(DESTDIR)$(DATADIR)/fixture.truth.json
	sed 's|@BINDIR@|$(PREFIX)/bin|g' systemd/mocapd.service.in >$(DESTDIR)$(UNITDIR)/mocapd.service
	chmod 0644 $(DESTDIR)$(UNITDIR)/mocapd.service
	install -m 0644 systemd/mocapd.socket $(DESTDIR)$(UNITDIR)/
	install -m 0644 systemd/mocapd-kiosk.conf $(DESTDIR)$(DATADIR)/mocapd-kiosk.conf.example
	install -m 0644 systemd/90-mocapd.rules $(DESTDIR)$(UDEVDIR)/
	install -m 0644 systemd/mocapd.sysusers $(DESTDIR)/usr/lib/sysusers.d/mocapd.conf
	install -m 0644 systemd/mocapd.tmpfiles $(DESTDIR)/usr/lib/tmpfiles.d/mocapd.conf
	test -e $(DESTDIR)$(SYSCONFDIR)/mocapd.conf || \
		install -m 0644 systemd/mocapd.conf $(DESTDIR)$(SYSCONFDIR)/mocapd.conf

# Unit tests of the daemon's parts link the daemon objects they test (the Makefile's
# TEST_HELPER_OBJS is defined after this file is read).
DAEMON_TEST_HELPERS := $(patsubst %.c,$(BUILD)/%.o,$(wildcard tests/lib/*.c))
DAEMON_TEST_OBJS := $(BUILD)/daemon/config.o $(BUILD)/daemon/take_bvh.o
$(BUILD)/tests/test_daemon_%: tests/unit/test_daemon_%.c $(DAEMON_TEST_OBJS) $(DAEMON_TEST_HELPERS) $(DAEMON_LIBS)
	@mkdir -p $(dir $@)
	$(LINK) $(CPPFLAGS) $(DAEMON_CFLAGS) $(CFLAGS) $(LDFLAGS) -o $@ -x c $< -x none $(DAEMON_TEST_OBJS) \
		$(DAEMON_TEST_HELPERS) $(DAEMON_LIBS) $(LDLIBS) $(DAEMON_LDLIBS)

# The configuration's fuzz target links the daemon object it fuzzes, and libinih.
$(BUILD)/fuzz/fuzz_mocapd_config: tests/fuzz/fuzz_mocapd_config.c $(BUILD)/daemon/config.o $(DAEMON_LIBS)
	@mkdir -p $(dir $@)
	$(LINK) $(CPPFLAGS) $(DAEMON_CFLAGS) $(CFLAGS) -fsanitize=fuzzer -o $@ -x c $< -x none \
		$(BUILD)/daemon/config.o $(DAEMON_LIBS) $(LDLIBS) $(DAEMON_LDLIBS)
