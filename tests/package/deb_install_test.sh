#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds the Debian package (CPack) and installs it with `dpkg -i` into a scratch root (dpkg
# --root with the maintainer scripts run chrootless under DPKG_ROOT, the way Debian bootstraps
# foreign roots), then checks the files, the conffile, the user and the state directory the
# postinst made, the enabled unit, `systemd-analyze verify` of the installed unit and that the
# installed plumbd accepts the installed config (--check-config); finally purges it again.
# Usage: deb_install_test.sh CPackConfig.cmake. Exit 77 (skipped) without dpkg-deb or root.
set -euo pipefail
config="$1"
for tool in dpkg dpkg-deb cpack; do
  command -v "$tool" >/dev/null || { echo "no $tool: skipped"; exit 77; }
done
if [[ $(id -u) -ne 0 ]]; then
  echo "not root (dpkg -i sets file owners, useradd writes the root's passwd): skipped"
  exit 77
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

cpack --config "$config" -G DEB -D CPACK_OUTPUT_FILE_PREFIX="$tmp/out" >"$tmp/cpack.log" 2>&1 ||
  { cat "$tmp/cpack.log"; fail "cpack"; }
deb="$(find "$tmp/out" -maxdepth 2 -name 'plumb_*.deb' | head -1)"
[[ -n "$deb" ]] || { cat "$tmp/cpack.log"; fail "no plumb_*.deb"; }
echo "package: $(basename "$deb") ($(du -k "$deb" | cut -f1) KiB)"
dpkg-deb --field "$deb" Package Version Architecture Depends
dpkg-deb --field "$deb" Depends | grep -q 'libc6' || fail "Depends not computed (no libc6)"
dpkg-deb --field "$deb" Recommends | grep -q 'python3-matplotlib' ||
  fail "Recommends lacks python3-matplotlib (plumb report's generator)"
dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles | grep -qx /etc/plumb/plumbd.yaml ||
  fail "/etc/plumb/plumbd.yaml is not a conffile"
echo "contents:"
dpkg-deb --contents "$deb" | awk '{ print "  " $1, $2, $6 }'

# The scratch root: an empty dpkg database (with the host's package list, so that Depends are
# checked against what this machine has), and base passwd/group files for useradd.
r="$tmp/root"
mkdir -p "$r/var/lib/dpkg/info" "$r/var/lib/dpkg/updates" "$r/etc"
cp /var/lib/dpkg/status "$r/var/lib/dpkg/status"
dpkg-query -W -f='${binary:Package}\n' | while read -r p; do : >"$r/var/lib/dpkg/info/$p.list"; done
: >"$r/var/lib/dpkg/available"
printf 'root:x:0:0:root:/root:/bin/bash\n' >"$r/etc/passwd"
printf 'root:x:0:\n' >"$r/etc/group"
printf 'root:*:19000:0:99999:7:::\n' >"$r/etc/shadow"
printf 'root:*::\n' >"$r/etc/gshadow"
chmod 0640 "$r/etc/shadow" "$r/etc/gshadow"
dpkg --root="$r" --force-script-chrootless --force-unsafe-io --log="$tmp/dpkg.log" \
     -i "$deb" >"$tmp/install.log" 2>&1 || { cat "$tmp/install.log"; fail "dpkg -i"; }
dpkg --root="$r" -s plumb | grep -q '^Status: install ok installed' || fail "not installed"
dpkg --root="$r" -s plumb | grep -q '^ /etc/plumb/plumbd.yaml [0-9a-f]' ||
  fail "dpkg does not track /etc/plumb/plumbd.yaml as a conffile"
echo "dpkg -i into $r: installed"

for f in usr/sbin/plumbd usr/bin/plumb usr/lib/systemd/system/plumbd.service \
         etc/plumb/plumbd.yaml; do
  [[ -f "$r/$f" ]] || fail "/$f not installed"
done
[[ -x "$r/usr/sbin/plumbd" && -x "$r/usr/bin/plumb" ]] || fail "binaries not executable"
grep -q '^plumb:x:[0-9]*:[0-9]*:.*:/var/lib/plumb:/usr/sbin/nologin$' "$r/etc/passwd" ||
  fail "postinst made no system user plumb: $(cat "$r/etc/passwd")"
uid="$(awk -F: '$1 == "plumb" { print $3 }' "$r/etc/passwd")"
((uid < 1000)) || fail "plumb is not a system user (uid $uid)"
[[ "$(stat -c '%u %a' "$r/var/lib/plumb")" == "$uid 750" ]] ||
  fail "/var/lib/plumb: $(stat -c '%u %a' "$r/var/lib/plumb"), want $uid 750"
[[ -L "$r/etc/systemd/system/multi-user.target.wants/plumbd.service" ]] ||
  fail "deb-systemd-helper did not enable plumbd.service"
echo "user plumb (uid $uid), /var/lib/plumb 0750, plumbd.service enabled"

unit="$r/usr/lib/systemd/system/plumbd.service"
grep -q '^ExecStart=/usr/sbin/plumbd --config /etc/plumb/plumbd.yaml ' "$unit" ||
  fail "installed unit: $(grep ^ExecStart "$unit")"
if command -v systemd-analyze >/dev/null; then
  # verify checks that ExecStart exists on this host: point it at the scratch root's plumbd
  # (its installed path was checked above); a bare scratch root cannot serve as --root (no
  # sysinit.target, no /bin/kill).
  mkdir -p "$tmp/verify"
  sed "s#^ExecStart=/usr/sbin/plumbd #ExecStart=$r/usr/sbin/plumbd #" "$unit" \
    >"$tmp/verify/plumbd.service"
  out="$(systemd-analyze verify "$tmp/verify/plumbd.service" 2>&1)" ||
    { echo "$out"; fail "systemd-analyze verify"; }
  [[ -z "$out" ]] || { echo "$out"; fail "systemd-analyze verify complained"; }
  echo "systemd-analyze verify: installed unit OK"
fi

out="$("$r/usr/sbin/plumbd" --check-config --config "$r/etc/plumb/plumbd.yaml" 2>&1)" ||
  { echo "$out"; fail "installed plumbd --check-config"; }
echo "$out"
grep -q ': ok$' <<<"$out" || fail "--check-config did not say ok"
"$r/usr/bin/plumb" --help >/dev/null 2>&1 || fail "installed plumb --help"

dpkg --root="$r" --force-script-chrootless --force-unsafe-io --log="$tmp/dpkg.log" \
     --purge plumb >"$tmp/purge.log" 2>&1 || { cat "$tmp/purge.log"; fail "dpkg --purge"; }
for f in usr/sbin/plumbd etc/plumb/plumbd.yaml var/lib/plumb \
         etc/systemd/system/multi-user.target.wants/plumbd.service; do
  [[ ! -e "$r/$f" ]] || fail "/$f left after purge"
done
echo "dpkg --purge: files, conffile, state and enablement removed"
