#!/bin/bash
# The .deb as an operator gets it: made by cpack from this build tree, unpacked into a scratch
# root, its tools, man pages and files checked there.   check_package.sh BUILD_DIR WORK_DIR
set -euo pipefail
build=$1 work=$2
rm -rf "$work" && mkdir -p "$work"
(cd "$build" && cpack -G DEB -B "$work/pkg" >"$work/cpack.log" 2>&1) || { cat "$work/cpack.log"; exit 1; }
deb=$(ls "$work"/pkg/hida_*.deb)
fail() { echo "package: $*" >&2; exit 1; }

depends=$(dpkg-deb -f "$deb" Depends)
for d in espeak-ng espeak-ng-data pocketsphinx-en-us; do
  [[ ", $depends," == *", $d "* || ", $depends," == *", $d,"* ]] || fail "Depends lacks $d: $depends"
done
dpkg-deb -e "$deb" "$work/control"
grep -qx /etc/hida/hida.yaml "$work/control/conffiles" || fail "/etc/hida/hida.yaml is not a conffile"
for s in postinst prerm postrm; do [ -x "$work/control/$s" ] || fail "no $s"; done
sh -n "$work/control/postinst" && sh -n "$work/control/prerm" && sh -n "$work/control/postrm"

dpkg -x "$deb" "$work/root"
r=$work/root
for f in etc/hida/hida.yaml usr/share/hida/models/hida-ddunet-s.safetensors usr/share/doc/hida/copyright \
         usr/lib/systemd/system/hida.service; do
  [ -f "$r/$f" ] || fail "missing /$f"
done
"$r/usr/bin/hida" --version | grep -qx "hida 0.1.0" || fail "hida --version"
"$r/usr/bin/hidactl" --version | grep -q "0.1.0" || fail "hidactl --version"
"$r/usr/bin/hidad" --help | grep -q "Usage: hidad" || fail "hidad --help"
for m in man1/hida.1 man1/hidactl.1 man8/hidad.8; do
  page=$(ls "$r/usr/share/man/$m"* | head -1)
  MANWIDTH=80 man -l "$page" 2>/dev/null | grep -q "^NAME" || fail "man -l $m"
done
echo "package: $(basename "$deb") installs into a scratch root; tools, man pages, conffile and scripts in place"
