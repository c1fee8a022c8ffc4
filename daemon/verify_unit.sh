#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Checks the installed systemd unit: `systemd-analyze verify` accepts it without a single
# complaint (unknown keys, unparsable values), and it keeps the protocol and hardening plumbd
# relies on. Usage: verify_unit.sh UNIT PLUMBD_BINARY. Exit 77 (skipped) without systemd-analyze.
set -euo pipefail
unit="$1"
binary="$2"
command -v systemd-analyze >/dev/null || { echo "no systemd-analyze: skipped"; exit 77; }
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
# verify wants the ExecStart binary to exist: point it at the built one.
sed "s#^ExecStart=[^ ]*#ExecStart=$binary#" "$unit" >"$tmp/plumbd.service"
out="$(systemd-analyze verify "$tmp/plumbd.service" 2>&1)" || { echo "$out"; exit 1; }
if [[ -n "$out" ]]; then
  echo "systemd-analyze verify complained:"
  echo "$out"
  exit 1
fi
for line in Type=notify NotifyAccess=main WatchdogSec= 'ExecReload=/bin/kill -HUP $MAINPID' \
            User=plumb SupplementaryGroups=video StateDirectory=plumb RuntimeDirectory=plumb \
            RuntimeDirectoryMode=0750 \
            ConfigurationDirectory=plumb ProtectSystem=strict DevicePolicy=closed \
            'DeviceAllow=char-video4linux rw' NoNewPrivileges=yes \
            CapabilityBoundingSet=CAP_NET_RAW SystemCallFilter=@system-service \
            'RestrictAddressFamilies=AF_UNIX AF_INET AF_INET6 AF_NETLINK AF_PACKET' \
            'IPAddressAllow=localhost link-local multicast'; do
  grep -qF -- "$line" "$unit" || { echo "missing: $line"; exit 1; }
done
# PrivateDevices= hides the cameras, PrivateNetwork= LCM and GigE Vision, PrivateUsers= makes
# CAP_NET_RAW useless (the packet socket needs it in the host's user namespace).
for forbidden in PrivateDevices= PrivateNetwork= PrivateUsers=; do
  if grep -q "^$forbidden" "$unit"; then echo "$forbidden breaks cameras or LCM"; exit 1; fi
done
echo "plumbd.service verified"
