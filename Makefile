# meshtune: one Makefile, read top to bottom.
#   make            all binaries into $(BUILD)/
#   make test       criterion suites + integration tests (scripts/run-tests)
#   make check      the same under AddressSanitizer + UBSan, plus a short libFuzzer run
#   make bench      the benchmarks under bench/
#   make install PREFIX=/usr/local
#   make clean

BUILD   ?= build
PREFIX  ?= /usr/local
CC      ?= cc
CXX     ?= c++
CLANG   ?= clang
OPT     ?= -O2 -g
SAN     ?=

CFLAGS_ALL   = -std=c11 $(OPT) -Wall -Wextra -Werror -D_POSIX_C_SOURCE=200809L \
               -D_DEFAULT_SOURCE $(SAN) $(shell pkg-config --cflags jansson libuv sqlite3) $(CFLAGS)
CXXFLAGS_ALL = -std=c++17 $(OPT) -Wall -Wextra -Werror -I/usr/include/netgen $(SAN) $(CXXFLAGS)
LDFLAGS_ALL  = $(SAN) -Wl,--as-needed $(LDFLAGS)
LIBS_JSON    = $(shell pkg-config --libs jansson)
LIBS_UV      = $(shell pkg-config --libs libuv)
LIBS_SQLITE  = $(shell pkg-config --libs sqlite3)
LIBS_SECCOMP = $(shell pkg-config --libs libseccomp)
LIBS_GMSH    = -lgmsh
NGLIB_DIR    = /usr/lib/x86_64-linux-gnu/netgen
LIBS_NGLIB   = -L$(NGLIB_DIR) -Wl,-rpath,$(NGLIB_DIR) -lnglib -linterface -lgeom2d -lmesh -lngcore

.DEFAULT_GOAL := all

# ---- libraries: one per folder, a static archive of the folder's .c files. Adding a folder is
# one line: $(eval $(call library,NAME,SOURCES)) defines SRC_NAME, OBJ_NAME and
# LIB_NAME = $(BUILD)/libNAME.a. Each depends only on the ones below it in LIBS_PROJECT. ----
define library
SRC_$(1) := $(2)
OBJ_$(1) := $$(SRC_$(1):%.c=$$(BUILD)/%.o)
LIB_$(1) := $$(BUILD)/lib$(1).a
$$(LIB_$(1)): $$(OBJ_$(1)) | $$(BUILD)/empty.o
	@mkdir -p $$(dir $$@)
	rm -f $$@
	ar rcs $$@ $$^ $$(if $$^,,$$(BUILD)/empty.o)
endef

# util: file reads, whole-fd writes, growable buffers and arrays, memory streams, signal names,
# folder removal, SHA-256, base64 (libc only)
$(eval $(call library,util,$(wildcard util/*.c)))
# mesh: the mesh model, MSH formats, regions, the paper's metric (no libuv, no SQLite)
$(eval $(call library,mesh,$(wildcard mesh/*.c)))
# pictures: SVG drawings of meshes, trajectories and studies; VTK output
$(eval $(call library,pictures,$(wildcard pictures/*.c)))
# ga: the genetic algorithm (pure computation, JSON state)
$(eval $(call library,ga,$(wildcard ga/*.c)))
# proto: the client protocol: JSON-RPC framing, requests, job specs (no sockets, no libuv)
$(eval $(call library,proto,$(wildcard proto/*.c)))
# daemon: everything in daemon/ but main.c, a library the tests link
$(eval $(call library,daemon,$(filter-out daemon/main.c,$(wildcard daemon/*.c))))

# ---- mesher workers: one binary per adapter. Adding an adapter is its file adapters/NAME.c
# plus its name in ADAPTERS (and ADAPTERS_BUILTIN when the daemon offers it without a registry
# entry); ADAPTER_OBJS.NAME / ADAPTER_LIBS.NAME / ADAPTER_LD.NAME add objects, libraries and a
# linker of its own. Every adapters/worker*.c is the worker's process model and protocol, linked
# into each binary; the rest of adapters/ (checks, parameter spaces, sandbox) is libadapters,
# which the daemon and the tests link too. ----
ADAPTERS         := gmsh netgen exec
ADAPTERS_BUILTIN := gmsh netgen
ADAPTER_LIBS.gmsh   := $(LIBS_GMSH)
ADAPTER_OBJS.netgen := $(BUILD)/adapters/nglib_shim.o
ADAPTER_LIBS.netgen := $(LIBS_NGLIB)
ADAPTER_LD.netgen   := $(CXX)

WORKER_SRC := $(wildcard adapters/worker*.c)
WORKER_OBJ := $(WORKER_SRC:%.c=$(BUILD)/%.o)
WORKERS    := $(ADAPTERS:%=$(BUILD)/meshtune-worker-%)
$(eval $(call library,adapters,$(filter-out $(WORKER_SRC) $(ADAPTERS:%=adapters/%.c), \
                                            $(wildcard adapters/*.c))))

DAEMON_BIN := $(if $(wildcard daemon/main.c),$(BUILD)/meshtuned)
CLIENT_SRC := $(wildcard client/*.c)
CLIENT_OBJ := $(CLIENT_SRC:%.c=$(BUILD)/%.o)
CLIENT_BIN := $(BUILD)/meshtune

LIBS_PROJECT = $(LIB_daemon) $(LIB_proto) $(LIB_adapters) $(LIB_ga) $(LIB_pictures) \
               $(LIB_mesh) $(LIB_util)
LIBS_SYSTEM  = $(LIBS_UV) $(LIBS_SQLITE) $(LIBS_JSON) $(LIBS_SECCOMP) -lm

TEST_SRC  := $(wildcard tests/test_*.c)
TEST_BIN  := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
BENCH_SRC := $(wildcard bench/bench_*.c)
BENCH_BIN := $(BENCH_SRC:bench/%.c=$(BUILD)/bench/%)

.PHONY: all test check bench install clean fuzz fuzz-rpc fuzz-geo
all: $(CLIENT_BIN) $(DAEMON_BIN) $(WORKERS)

$(BUILD)/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -MMD -MP -c $< -o $@

$(BUILD)/%.o: %.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS_ALL) -MMD -MP -c $< -o $@

# ---- the store's schema: sql/schema.sql becomes a C string literal for daemon/store.c, so the
# schema has one source. Escapes \ and " and ? (no trigraphs); one "line\n" per line. ----
$(BUILD)/gen/schema_sql.h: sql/schema.sql
	@mkdir -p $(dir $@)
	sed -e 's/\\/\\\\/g' -e 's/"/\\"/g' -e 's/?/\\?/g' -e 's/^/"/' -e 's/$$/\\n"/' $< >$@.tmp
	mv $@.tmp $@
$(BUILD)/daemon/store.o: $(BUILD)/gen/schema_sql.h
$(BUILD)/daemon/store.o: CFLAGS_ALL += -I$(BUILD)/gen

# An archive with no members is still a valid archive for the linker.
$(BUILD)/empty.o:
	@mkdir -p $(dir $@)
	echo 'typedef int meshtune_empty;' | $(CC) -x c -c - -o $@

# The daemon's built-in adapters, as C string literals: -DADAPTERS_BUILTIN='"gmsh", "netgen"'.
comma := ,
space := $(subst x, ,x)
$(BUILD)/daemon/adapters_config.o: CFLAGS_ALL += \
    -DADAPTERS_BUILTIN='$(subst $(space),$(comma) ,$(patsubst %,"%",$(ADAPTERS_BUILTIN)))'
$(BUILD)/daemon/adapters_config.o: Makefile

$(CLIENT_BIN): $(CLIENT_OBJ) $(LIBS_PROJECT)
	$(CC) $(LDFLAGS_ALL) -o $@ $(CLIENT_OBJ) $(LIBS_PROJECT) $(LIBS_SYSTEM)

$(BUILD)/meshtuned: $(BUILD)/daemon/main.o $(LIBS_PROJECT)
	$(CC) $(LDFLAGS_ALL) -o $@ $< $(LIBS_PROJECT) $(LIBS_SYSTEM)

define worker
$$(BUILD)/meshtune-worker-$(1): $$(BUILD)/adapters/$(1).o $$(ADAPTER_OBJS.$(1)) $$(WORKER_OBJ) \
                              $$(LIB_adapters) $$(LIB_mesh) $$(LIB_util)
	$$(or $$(ADAPTER_LD.$(1)),$$(CC)) $$(LDFLAGS_ALL) -o $$@ $$^ $$(ADAPTER_LIBS.$(1)) \
	    $$(LIBS_JSON) $$(LIBS_SECCOMP) -lm
endef
$(foreach a,$(ADAPTERS),$(eval $(call worker,$(a))))

$(BUILD)/tests/%: tests/%.c $(LIBS_PROJECT)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(LDFLAGS_ALL) -o $@ $< $(LIBS_PROJECT) -lcriterion $(LIBS_GMSH) \
	    $(LIBS_SYSTEM)

# bench_pool meshes in-process through the gmsh adapter itself, the worker's own code path.
$(BUILD)/bench/bench_pool: bench/bench_pool.c $(BUILD)/adapters/gmsh.o $(LIBS_PROJECT)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(LDFLAGS_ALL) -o $@ $< $(BUILD)/adapters/gmsh.o $(LIBS_PROJECT) \
	    $(LIBS_GMSH) $(LIBS_SYSTEM)

# bench_daemon's load generator is a module of its own (bench/daemon_load.c).
$(BUILD)/bench/bench_daemon: bench/bench_daemon.c bench/daemon_load.c bench/daemon_load.h \
                             $(LIBS_PROJECT)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(LDFLAGS_ALL) -o $@ bench/bench_daemon.c bench/daemon_load.c \
	    $(LIBS_PROJECT) $(LIBS_GMSH) $(LIBS_SYSTEM)

$(BUILD)/bench/%: bench/%.c $(LIBS_PROJECT)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(LDFLAGS_ALL) -o $@ $< $(LIBS_PROJECT) $(LIBS_GMSH) $(LIBS_SYSTEM)

test: all $(TEST_BIN)
	BUILD=$(BUILD) scripts/run-tests

# The fuzz target is built with clang's libFuzzer; its crash corpus lives in tests/fuzz/corpus
# and is also replayed by tests/test_msh.c, so a fixed crash stays fixed without clang.
FUZZ_BIN := $(BUILD)/fuzz/fuzz_msh
FUZZ_SECONDS ?= 60
$(FUZZ_BIN): tests/fuzz/fuzz_msh.c $(SRC_mesh) $(SRC_util)
	@mkdir -p $(dir $@)
	$(CLANG) -std=c11 -g -O1 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE \
	    -fsanitize=fuzzer,address,undefined -o $@ $^ $(LIBS_JSON) -lm
fuzz: $(FUZZ_BIN)
	@mkdir -p $(BUILD)/fuzz/work
	$(FUZZ_BIN) -max_total_time=$(FUZZ_SECONDS) -max_len=65536 -timeout=10 \
	    -artifact_prefix=$(BUILD)/fuzz/ $(BUILD)/fuzz/work tests/fuzz/corpus

# ---- fuzz-rpc: line framing + request decoding + job.submit validation (proto/). Crashes
# found here are copied into tests/fuzz/corpus_rpc and replayed by tests/test_rpc.c. ----
FUZZ_RPC_BIN := $(BUILD)/fuzz/fuzz_rpc
FUZZ_RPC_SECONDS ?= 30
$(FUZZ_RPC_BIN): tests/fuzz/fuzz_rpc.c $(SRC_proto) $(SRC_ga) $(SRC_pictures) $(SRC_mesh) \
                 $(SRC_util) adapters/space.c adapters/geo_check.c adapters/geo_skip.c \
                 adapters/geo_bundle.c adapters/geo_lex.c
	@mkdir -p $(dir $@)
	$(CLANG) -std=c11 -g -O1 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE \
	    -fsanitize=fuzzer,address,undefined $(shell pkg-config --cflags jansson) \
	    -o $@ $^ $(LIBS_JSON) -lm
fuzz-rpc: $(FUZZ_RPC_BIN)
	@mkdir -p $(BUILD)/fuzz/work_rpc
	$(FUZZ_RPC_BIN) -max_total_time=$(FUZZ_RPC_SECONDS) -max_len=8192 -timeout=10 \
	    -artifact_prefix=$(BUILD)/fuzz/rpc- $(BUILD)/fuzz/work_rpc tests/fuzz/corpus_rpc
# ---- end fuzz-rpc ----

# ---- fuzz-geo: the .geo check and bundle unpacking the daemon runs on every submitted script
# (adapters/geo_check.h). Crashes found here go into tests/fuzz/corpus_geo, which
# tests/test_geo_check.c replays. ----
FUZZ_GEO_BIN := $(BUILD)/fuzz/fuzz_geo
FUZZ_GEO_SECONDS ?= 30
$(FUZZ_GEO_BIN): tests/fuzz/fuzz_geo.c adapters/geo_check.c adapters/geo_skip.c \
                 adapters/geo_bundle.c adapters/geo_lex.c
	@mkdir -p $(dir $@)
	$(CLANG) -std=c11 -g -O1 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE \
	    -fsanitize=fuzzer,address,undefined -o $@ $^
fuzz-geo: $(FUZZ_GEO_BIN)
	@mkdir -p $(BUILD)/fuzz/work_geo
	$(FUZZ_GEO_BIN) -max_total_time=$(FUZZ_GEO_SECONDS) -max_len=16384 -timeout=10 \
	    -artifact_prefix=$(BUILD)/fuzz/geo- $(BUILD)/fuzz/work_geo tests/fuzz/corpus_geo

check:
	$(MAKE) BUILD=build/san OPT="-O1 -g" \
	    SAN="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all" test
	$(MAKE) BUILD=build/san fuzz FUZZ_SECONDS=45
	$(MAKE) BUILD=build/san fuzz-rpc
	$(MAKE) BUILD=build/san fuzz-geo

bench: all $(BENCH_BIN)
	BUILD=$(BUILD) scripts/run-bench

# Binaries and the bundled geometry under PREFIX; the systemd unit (its paths rewritten to
# PREFIX) and a default config that is never overwritten once an operator has one.
SYSCONFDIR     ?= /etc
SYSTEMDUNITDIR ?= /lib/systemd/system
install: all
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/share/meshtune \
	    $(DESTDIR)$(PREFIX)/share/doc/meshtune $(DESTDIR)$(SYSCONFDIR)/meshtune \
	    $(DESTDIR)$(SYSTEMDUNITDIR)
	install -m 755 $(CLIENT_BIN) $(DAEMON_BIN) $(WORKERS) $(DESTDIR)$(PREFIX)/bin/
	cp -r data/. $(DESTDIR)$(PREFIX)/share/meshtune/
	install -d $(DESTDIR)$(PREFIX)/share/doc/meshtune/proto \
	    $(DESTDIR)$(PREFIX)/share/doc/meshtune/adapters $(DESTDIR)$(PREFIX)/share/doc/meshtune/ga
	install -m 644 README.md $(DESTDIR)$(PREFIX)/share/doc/meshtune/
	install -m 644 proto/PROTOCOL.md $(DESTDIR)$(PREFIX)/share/doc/meshtune/proto/
	install -m 644 adapters/PROTOCOL.md $(DESTDIR)$(PREFIX)/share/doc/meshtune/adapters/
	install -m 644 ga/README.md $(DESTDIR)$(PREFIX)/share/doc/meshtune/ga/
	cp -r docs $(DESTDIR)$(PREFIX)/share/doc/meshtune/
	cp -r adapters/examples $(DESTDIR)$(PREFIX)/share/meshtune/
	sed -e 's|/usr/local|$(PREFIX)|g' -e 's|/etc/meshtune|$(SYSCONFDIR)/meshtune|g' \
	    systemd/meshtuned.service > $(DESTDIR)$(SYSTEMDUNITDIR)/meshtuned.service
	[ -e $(DESTDIR)$(SYSCONFDIR)/meshtune/meshtuned.json ] || \
	    install -m 644 systemd/meshtuned.json $(DESTDIR)$(SYSCONFDIR)/meshtune/meshtuned.json

clean:
	rm -rf build

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
