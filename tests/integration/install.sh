#!/usr/bin/env bash
# `make install` into a scratch DESTDIR puts everything an operator reads or runs in place:
# the binaries, the bundled geometry and adapter examples, the systemd unit with its paths
# rewritten, the default config, and every document the README links to.
set -u
BUILD=${BUILD:-build}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail() { echo "install: $*" >&2; exit 1; }

make -s install BUILD="$BUILD" DESTDIR="$tmp" PREFIX=/opt/mt SYSCONFDIR=/opt/mt/etc \
    SYSTEMDUNITDIR=/opt/mt/systemd >"$tmp/log" 2>&1 || { cat "$tmp/log"; fail "make install failed"; }
p="$tmp/opt/mt"
for f in bin/meshtune bin/meshtuned bin/meshtune-worker-gmsh bin/meshtune-worker-netgen \
         bin/meshtune-worker-exec; do
    [ -x "$p/$f" ] || fail "$f missing or not executable"
done
for f in share/meshtune/fillet.geo share/meshtune/examples/gmsh-exec.json \
         share/doc/meshtune/README.md share/doc/meshtune/proto/PROTOCOL.md \
         share/doc/meshtune/adapters/PROTOCOL.md share/doc/meshtune/ga/README.md \
         etc/meshtune/meshtuned.json systemd/meshtuned.service; do
    [ -s "$p/$f" ] || fail "$f missing"
done
# Every picture the installed README shows is installed beside it.
for img in $(grep -o 'docs/[a-z-]*\.svg' README.md | sort -u); do
    [ -s "$p/share/doc/meshtune/$img" ] || fail "$img (shown by the README) missing"
done
grep -q '/usr/local' "$p/systemd/meshtuned.service" && fail "the unit still names /usr/local"
grep -q '/opt/mt/bin/meshtuned' "$p/systemd/meshtuned.service" || fail "the unit does not start /opt/mt/bin/meshtuned"
echo "install: ok"
