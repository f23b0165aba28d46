#!/bin/bash
# Least privilege, for real (docs/linux-backend.md, "Least privilege"): start
# qfusiond (sim backend) and the privilege probe (the linux backend's kept
# set) as root and as nobody through setpriv with inheritable + ambient
# CAP_NET_RAW and CAP_SYS_NICE, read /proc/PID/status while they run, and
# compare CapInh, CapPrm, CapEff, CapBnd, CapAmb, NoNewPrivs and Uid with the
# exact expected values. Also: the refusals (linux backend as root without
# --user, --user when not root, a write path outside the state/log dirs).
#
#   privilege_test.sh QFUSIOND PROBE WORKDIR
set -u
Q=$1
PROBE=$2
W=$3
fails=0
checks=0
pid=

die() {
  echo "FAIL: $*"
  [ -n "$pid" ] && kill -KILL "$pid" 2>/dev/null
  exit 1
}
[ "$(id -u)" -eq 0 ] || die "must run as root (it starts processes as root and as nobody)"
command -v setpriv >/dev/null || die "setpriv not found: install util-linux (Essential on Debian)"

rm -rf "$W"
mkdir -p "$W"
chmod 0777 "$W"

NET_RAW=0000000000002000                # 1 << 13
NET_RAW_SYS_NICE=0000000000802000       # 1 << 13 | 1 << 23
NONE=0000000000000000
PARENT_BND=$(awk '$1 == "CapBnd:" { print $2 }' /proc/$$/status)
SETPRIV=(setpriv --reuid=nobody --regid=nogroup --clear-groups --inh-caps=+net_raw,+sys_nice
         --ambient-caps=+net_raw,+sys_nice)

# The setpriv line does grant both capabilities (so a zero below is a drop).
amb=$("${SETPRIV[@]}" awk '$1 == "CapAmb:" { print $2 }' /proc/self/status)
[ "$amb" = "$NET_RAW_SYS_NICE" ] || die "setpriv did not grant the ambient capabilities (CapAmb $amb)"

field() { awk -v k="$2:" '$1 == k { print $2 }' "/proc/$1/status"; }

expect() {  # expect NAME PID FIELD VALUE
  checks=$((checks + 1))
  local got
  got=$(field "$2" "$3")
  if [ "$got" != "$4" ]; then
    echo "FAIL: $1: $3 is '$got', expected '$4'"
    fails=$((fails + 1))
  fi
}

# start NAME READY_PATTERN CMD...: runs CMD in the background, waits for the
# pattern in its output (the drop is done by then). Sets pid.
start() {
  local name=$1 pat=$2 k
  shift 2
  rm -f "$W/$name.log"
  "$@" >"$W/$name.log" 2>&1 &
  pid=$!
  for k in $(seq 1 1000); do
    grep -q "$pat" "$W/$name.log" 2>/dev/null && return 0
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.01
  done
  cat "$W/$name.log"
  die "$name: no '$pat' line"
}

stop() {
  kill -KILL "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  pid=
}

check_set() {  # check_set NAME UID INH PRM EFF BND AMB
  expect "$1" "$pid" Uid "$2"
  expect "$1" "$pid" CapInh "$3"
  expect "$1" "$pid" CapPrm "$4"
  expect "$1" "$pid" CapEff "$5"
  expect "$1" "$pid" CapBnd "$6"
  expect "$1" "$pid" CapAmb "$7"
  expect "$1" "$pid" NoNewPrivs 1
  echo "$1: $(grep 'privileges:' "$W/$1.log" | sed 's/.*privileges: //')"
}

SIM=(--duration 20 --pacing 1 --print none)

# 1. qfusiond, sim backend, as root: no capability at all, bounding set empty.
start qfusiond-root "sim backend" "$Q" "${SIM[@]}"
check_set qfusiond-root 0 $NONE $NONE $NONE $NONE $NONE
stop

# 2. ... as nobody with CAP_NET_RAW + CAP_SYS_NICE offered: both dropped; the
#    bounding set stays (no CAP_SETPCAP), moot under NoNewPrivs.
start qfusiond-nobody "sim backend" "${SETPRIV[@]}" "$Q" "${SIM[@]}"
check_set qfusiond-nobody 65534 $NONE $NONE $NONE "$PARENT_BND" $NONE
stop

# 3. ... as root with --user nobody: switched, nothing kept.
start qfusiond-user "sim backend" "$Q" --user nobody "${SIM[@]}"
check_set qfusiond-user 65534 $NONE $NONE $NONE $NONE $NONE
expect qfusiond-user "$pid" Gid 65534
stop

# 4. The linux backend's set (probe): root --user nobody keeps CAP_NET_RAW only.
start probe-user ready "$PROBE" --keep net_raw --user nobody
check_set probe-user 65534 $NONE $NET_RAW $NET_RAW $NET_RAW $NONE
stop

# 5. ... with SCHED_FIFO configured, as root staying root (--allow-root).
start probe-root ready "$PROBE" --keep net_raw,sys_nice
check_set probe-root 0 $NONE $NET_RAW_SYS_NICE $NET_RAW_SYS_NICE $NET_RAW_SYS_NICE $NONE
stop

# 6. ... as nobody through setpriv, SCHED_FIFO configured: both kept, not ambient.
start probe-nobody-rt ready "${SETPRIV[@]}" "$PROBE" --keep net_raw,sys_nice
check_set probe-nobody-rt 65534 $NONE $NET_RAW_SYS_NICE $NET_RAW_SYS_NICE "$PARENT_BND" $NONE
stop

# 7. ... as nobody through setpriv, no SCHED_FIFO: CAP_SYS_NICE dropped.
start probe-nobody ready "${SETPRIV[@]}" "$PROBE" --keep net_raw
check_set probe-nobody 65534 $NONE $NET_RAW $NET_RAW "$PARENT_BND" $NONE
stop

# 8. Refusals, each with its exit code and message.
refuse() {  # refuse NAME CODE PATTERN CMD...
  local name=$1 code=$2 pat=$3 rc
  shift 3
  checks=$((checks + 1))
  "$@" >"$W/$name.log" 2>&1
  rc=$?
  if [ "$rc" -ne "$code" ] || ! grep -q "$pat" "$W/$name.log"; then
    echo "FAIL: $name: exit $rc (expected $code), output:"
    sed 's/^/  /' "$W/$name.log"
    fails=$((fails + 1))
  else
    echo "$name: $(grep -m1 "$pat" "$W/$name.log" | sed 's/^qfusiond: //')"
  fi
}
refuse linux-as-root 2 "refusing to run the linux backend as root" "$Q" --backend linux --duration 1
refuse user-not-root 1 "needs to be started as root" "${SETPRIV[@]}" "$Q" --user nobody "${SIM[@]}"
refuse no-such-user 1 "no such user" "$Q" --user qfusion-no-such-user "${SIM[@]}"
mkdir -p "$W/state" "$W/logs" "$W/elsewhere"
cat >"$W/paths.toml" <<TOML
[paths]
state_dir = "$W/state"
log_dir = "$W/logs"
TOML
refuse stats-outside 2 "refused: --stats = $W/elsewhere/stats.txt resolves to" \
  "$Q" --config "$W/paths.toml" --stats "$W/elsewhere/stats.txt" "${SIM[@]}"
ln -s ../elsewhere "$W/state/escape"
refuse record-symlink 2 "refused: recording.dir (or --record) = $W/state/escape/rec resolves to $W/elsewhere/rec" \
  "$Q" --config "$W/paths.toml" --record "$W/state/escape/rec" "${SIM[@]}"
refuse record-dotdot 2 "outside the directories qfusiond may write" \
  "$Q" --config "$W/paths.toml" --record "$W/logs/../elsewhere/rec" "${SIM[@]}"
STATE_DIRECTORY="$W/elsewhere" refuse env-roots 2 "\$STATE_DIRECTORY = $W/elsewhere" \
  "$Q" --config "$W/paths.toml" --stats /tmp/qfusion-stats-outside.txt "${SIM[@]}"
# ... and the same paths inside are accepted (short run, exit 0).
checks=$((checks + 1))
if "$Q" --config "$W/paths.toml" --stats "$W/logs/stats.txt" --record "$W/state/rec" --duration 3 --pacing 0 \
  --print none >"$W/inside.log" 2>&1 && [ -s "$W/logs/stats.txt" ] && [ -s "$W/state/checkpoint" ]; then
  echo "inside: accepted: $(grep 'writes:' "$W/inside.log" | sed 's/^qfusiond: //')"
else
  echo "FAIL: inside: a run with every write path inside was not accepted"
  sed 's/^/  /' "$W/inside.log"
  fails=$((fails + 1))
fi

echo "privilege test: $checks checks, $fails failed"
[ "$fails" -eq 0 ]
