#!/usr/bin/env bash
# tests/package: builds the .deb with cpack into a scratch directory, unpacks
# it with dpkg -x into a scratch root and checks it (ctest package_deb):
#   - file name, Package / Version / Architecture / Depends fields
#   - every expected file, its mode and owner; nothing unexpected in /usr/bin
#   - the maintainer scripts (conffiles, postinst with systemd-sysusers)
#   - the programs are ELF for the target machine, and each DT_NEEDED
#     library belongs to a package named in Depends
#   - the unpacked /etc/qfusion/qfusiond.toml parses (qfusiond's parser)
#     and the unpacked programs start (--version / --help)
#   - systemd-sysusers creates the user from the packaged sysusers.d file
#   - systemd-analyze verify accepts the unit (where systemd-analyze exists)
set -euo pipefail

build= work= arch= machine= multiarch= version= emulator= config_check=
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build=$2 ;;
    --work) work=$2 ;;
    --arch) arch=$2 ;;
    --machine) machine=$2 ;;
    --multiarch) multiarch=$2 ;;
    --version) version=$2 ;;
    --emulator) emulator=$2 ;;
    --config-check) config_check=$2 ;;
    *) echo "check_deb.sh: unknown argument $1" >&2; exit 2 ;;
  esac
  shift 2
done
IFS='|' read -r -a emu <<<"$emulator"
# CMAKE_LIBRARY_ARCHITECTURE can be empty (a compiler CMake could not ask):
# the host's multiarch triplet then.
if [[ -z "$multiarch" ]]; then
  multiarch=$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || gcc -print-multiarch)
fi

failures=0
not_run=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
ok() { echo "ok: $*"; }

rm -rf "$work"
mkdir -p "$work/out" "$work/root"

# --- cpack ------------------------------------------------------------------
if ! cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/out" >"$work/cpack.log" 2>&1; then
  cat "$work/cpack.log" >&2
  echo "FAIL: cpack -G DEB failed" >&2
  exit 1
fi
deb="$work/out/qfusion_${version}_${arch}.deb"
if [[ ! -f "$deb" ]]; then
  ls -l "$work/out" >&2
  echo "FAIL: expected $deb" >&2
  exit 1
fi
ok "built $(basename "$deb") ($(stat -c %s "$deb") bytes)"

field() { dpkg-deb -f "$deb" "$1"; }
[[ "$(field Package)" == qfusion ]] || fail "Package: $(field Package)"
[[ "$(field Version)" == "$version" ]] || fail "Version: $(field Version), expected $version"
[[ "$(field Architecture)" == "$arch" ]] || fail "Architecture: $(field Architecture), expected $arch"
depends=$(field Depends)
ok "Architecture $(field Architecture); Depends: $depends"
# Package names in Depends (version constraints dropped).
dep_names=$(tr ',' '\n' <<<"$depends" | sed -E 's/\(.*\)//; s/[[:space:]]//g' | grep -v '^$')
for p in libc6 libstdc++6 libgpiod2 libtomlplusplus3; do
  grep -qx "$p" <<<"$dep_names" || fail "Depends lacks $p"
done

# --- contents -----------------------------------------------------------------
dpkg-deb -x "$deb" "$work/root"
root="$work/root"
# path mode
expected=(
  "usr/bin/qfusiond 755"
  "usr/bin/qfusion-replay 755"
  "usr/bin/qfusion-sim 755"
  "usr/bin/qfusion-sim-record 755"
  "etc/qfusion/qfusiond.toml 644"
  "usr/share/qfusion/qfusion.dbc 644"
  "usr/lib/systemd/system/qfusiond.service 644"
  "usr/lib/sysusers.d/qfusion.conf 644"
  "usr/lib/udev/rules.d/60-qfusion-gpio.rules 644"
  "usr/share/doc/qfusion/README.md 644"
  "usr/share/doc/qfusion/deploy.md 644"
  "usr/share/doc/qfusion/linux-backend.md 644"
  "usr/share/doc/qfusion/can-protocol.md 644"
  "usr/share/doc/qfusion/examples/qfusiond.toml 644"
)
for e in "${expected[@]}"; do
  path=${e% *}
  mode=${e#* }
  if [[ ! -f "$root/$path" ]]; then
    fail "missing /$path"
    continue
  fi
  got=$(stat -c %a "$root/$path")
  [[ "$got" == "$mode" ]] || fail "/$path has mode $got, expected $mode"
done
ok "${#expected[@]} expected files present with their modes"
# Owner root:root for every entry of the archive (dpkg-deb -c: "root/root").
bad_owner=$(dpkg-deb -c "$deb" | awk '$2 != "root/root"' || true)
[[ -z "$bad_owner" ]] || fail "entries not owned by root/root: $bad_owner"
# /usr/bin holds exactly the packaged programs (no test binaries leaked in).
extra=$(cd "$root/usr/bin" && ls | grep -vxE 'qfusiond|qfusion-replay|qfusion-sim|qfusion-sim-record|qfusion-monitor' || true)
[[ -z "$extra" ]] || fail "unexpected programs in /usr/bin: $extra"

# --- maintainer scripts -------------------------------------------------------
dpkg-deb -e "$deb" "$work/control"
grep -qx /etc/qfusion/qfusiond.toml "$work/control/conffiles" || fail "conffiles lacks /etc/qfusion/qfusiond.toml"
for s in postinst prerm postrm; do
  [[ -f "$work/control/$s" ]] || { fail "no $s"; continue; }
  [[ "$(stat -c %a "$work/control/$s")" == 755 ]] || fail "$s mode $(stat -c %a "$work/control/$s")"
  sh -n "$work/control/$s" || fail "$s: shell syntax error"
done
grep -q 'systemd-sysusers qfusion.conf' "$work/control/postinst" || fail "postinst does not run systemd-sysusers"
grep -q 'adduser --system' "$work/control/postinst" || fail "postinst has no adduser fallback"

# --- binaries: machine and libraries -----------------------------------------
for b in qfusiond qfusion-replay qfusion-sim qfusion-sim-record; do
  f="$root/usr/bin/$b"
  [[ -f "$f" ]] || continue
  m=$(readelf -h "$f" | sed -nE 's/^[[:space:]]*Machine:[[:space:]]+(.*)$/\1/p')
  [[ "$m" == "$machine" ]] || fail "$b is for '$m', expected '$machine'"
  if readelf -S "$f" | grep -q '\.debug_info'; then fail "$b is not stripped"; fi
  for so in $(readelf -d "$f" | sed -nE 's/.*\(NEEDED\).*\[(.*)\]/\1/p'); do
    lib=""
    for dir in "/usr/lib/$multiarch" "/lib/$multiarch"; do
      if [[ -e "$dir/$so" ]]; then lib="$dir/$so"; break; fi
    done
    if [[ -z "$lib" ]]; then
      fail "$b needs $so: not found in /usr/lib/$multiarch (target -dev package missing?)"
      continue
    fi
    owner=$(dpkg -S "$lib" 2>/dev/null | head -n 1 | cut -d: -f1 || true)
    if [[ -z "$owner" ]]; then
      # usrmerge: dpkg knows the /lib path, the file lives in /usr/lib.
      owner=$(dpkg -S "${lib#/usr}" 2>/dev/null | head -n 1 | cut -d: -f1 || true)
    fi
    if [[ -z "$owner" ]]; then
      fail "$b needs $so ($lib): no package owns it"
    elif ! grep -qx "$owner" <<<"$dep_names"; then
      fail "$b needs $so from package $owner, which Depends does not name"
    fi
  done
done
ok "programs are '$machine'; every DT_NEEDED library's package is in Depends"

# --- the unpacked config and programs ----------------------------------------
if out=$("${emu[@]}" "$config_check" "$root/etc/qfusion/qfusiond.toml" --board 2>&1); then
  ok "$out"
else
  fail "the packaged /etc/qfusion/qfusiond.toml: $out"
fi
# The unpacked programs start with the libraries of this machine (or of the
# target under qemu): the package's binaries, not the build tree's.
if v=$("${emu[@]}" "$root/usr/bin/qfusiond" --version 2>&1) && grep -q "$version" <<<"$v"; then
  ok "qfusiond --version: $v"
else
  fail "unpacked qfusiond --version: $v"
fi
for b in qfusion-replay qfusion-sim qfusion-sim-record; do
  "${emu[@]}" "$root/usr/bin/$b" --help >/dev/null 2>&1 || fail "unpacked $b --help failed"
done

# --- sysusers.d: the user the unit runs as -----------------------------------
if command -v systemd-sysusers >/dev/null 2>&1; then
  sysroot="$work/sysroot"
  mkdir -p "$sysroot/etc"
  systemd-sysusers --root="$sysroot" "$root/usr/lib/sysusers.d/qfusion.conf" 2>"$work/sysusers.log" ||
    fail "systemd-sysusers: $(cat "$work/sysusers.log")"
  grep -qE '^qfusion:x:[0-9]+:[0-9]+:[^:]*:/var/lib/qfusion:/usr/sbin/nologin$' "$sysroot/etc/passwd" ||
    fail "sysusers did not create the system user qfusion: $(cat "$sysroot/etc/passwd" 2>/dev/null)"
  grep -qE '^gpio:x:[0-9]+:(.*,)?qfusion(,.*)?$' "$sysroot/etc/group" ||
    fail "qfusion is not in the group gpio: $(cat "$sysroot/etc/group" 2>/dev/null)"
  uid=$(awk -F: '$1 == "qfusion" { print $3 }' "$sysroot/etc/passwd")
  [[ -n "$uid" && "$uid" -lt 1000 && "$uid" -gt 0 ]] || fail "qfusion uid '$uid' is not a system uid"
  ok "systemd-sysusers creates qfusion (uid $uid) in group gpio"
else
  echo "SKIPPED: systemd-sysusers not installed; sysusers.d file not exercised (scripts/bootstrap.sh installs systemd)"
  not_run=$((not_run + 1))
fi

# --- the unit -----------------------------------------------------------------
unit="$root/usr/lib/systemd/system/qfusiond.service"
for key in "User=qfusion" "Restart=on-failure" "ProtectSystem=strict" "StateDirectory=qfusion" \
           "LogsDirectory=qfusion" "ConfigurationDirectory=qfusion" "NoNewPrivileges=yes" \
           "AmbientCapabilities=CAP_NET_RAW CAP_SYS_NICE" "CapabilityBoundingSet=CAP_NET_RAW CAP_SYS_NICE" \
           "ExecStart=/usr/bin/qfusiond --config /etc/qfusion/qfusiond.toml"; do
  grep -qxF "$key" "$unit" || fail "unit lacks '$key'"
done
grep -q '^RestrictRealtime=yes' "$unit" && fail "RestrictRealtime=yes would forbid SCHED_FIFO"
if command -v systemd-analyze >/dev/null 2>&1; then
  # verify needs ExecStart='s program to exist and the host's targets
  # (multi-user.target, sysinit.target): a copy of the unit whose ExecStart
  # names the unpacked qfusiond, verified against the host's systemd.
  mkdir -p "$work/verify"
  sed "s|^ExecStart=/usr/bin/qfusiond |ExecStart=$root/usr/bin/qfusiond |" "$unit" >"$work/verify/qfusiond.service"
  grep -q "^ExecStart=$root/usr/bin/qfusiond " "$work/verify/qfusiond.service" || fail "ExecStart not rewritten"
  if systemd-analyze verify --man=no "$work/verify/qfusiond.service" >"$work/verify.log" 2>&1 &&
     ! grep -q . "$work/verify.log"; then
    ok "systemd-analyze verify: clean"
  else
    fail "systemd-analyze verify: $(cat "$work/verify.log")"
  fi
  # The hardening as systemd scores it: 0 (locked down) .. 10 (exposed). The
  # unit scores 2.0 ("OK"); the bound 2.5 catches a dropped option or two.
  if systemd-analyze security --offline=yes --man=no --threshold=25 "$work/verify/qfusiond.service" \
       >"$work/security.log" 2>&1; then
    ok "systemd-analyze security: $(grep -o 'Overall exposure level.*' "$work/security.log")"
  else
    fail "systemd-analyze security above 2.5: $(tail -n 3 "$work/security.log")"
  fi
else
  echo "SKIPPED: systemd-analyze not installed; unit not verified (scripts/bootstrap.sh installs systemd)"
  not_run=$((not_run + 1))
fi

if [[ $failures -ne 0 ]]; then
  echo "check_deb.sh: $failures check(s) failed" >&2
  exit 1
fi
# Checks that could not run make the whole test a skip (ctest: exit 77), not
# a pass; scripts/test.sh fails on skips under CI=true.
if [[ $not_run -ne 0 ]]; then
  echo "check_deb.sh: $not_run check group(s) not run" >&2
  exit 77
fi
echo "check_deb.sh: $(basename "$deb"): all checks passed"
