#!/bin/bash
# qfusion-monitor in a real terminal (tmux, 120x40, detached): a simulated
# session recorded (qfusion-sim-record), replayed (qfusion-replay
# --out-candump, --csv) and played by the monitor at 4x. The screen, read
# with capture-pane, must show what the log holds, computed apart by
# monitor_expect.py (its own decode of the frames, the decisions from the
# replay's shots CSV): frame / fused / status set counts, last accel, fused
# flags, health, bias and its sigma, rejected shots, decision counts. Then:
# space pauses (the counts hold for 1 s) and resumes; a 60x15 window gets
# the "terminal too small" line and 120x40 the screen again; q exits 0 with
# the tty settings as before (stty -g) and the screen restored. Last, a
# damaged copy of the log (a bad CRC, a garbage line) through --no-ui --dump:
# both counted.
#
#   monitor_tmux_test.sh MONITOR SIM_RECORD REPLAY CONFIG WORKDIR
# Exit 77 only when tmux is missing outside CI (CI=true: a failure).
set -u
MON=$1 REC=$2 REPLAY=$3 CFG=$4 W=$5
HERE=$(cd "$(dirname "$0")" && pwd)
if ! command -v tmux >/dev/null; then
  echo "tmux not found (scripts/bootstrap.sh installs it)"
  [ "${CI:-}" = true ] && exit 1
  exit 77
fi
rm -rf "$W" && mkdir -p "$W" || exit 1
fail() { echo "FAIL: $*"; [ -f "$W/screen.txt" ] && sed 's/^/  | /' "$W/screen.txt"; exit 1; }

"$REC" --config "$CFG" --out "$W/rec" --duration 20 --seed 3 --expect > "$W/record.txt" 2>&1 || fail "qfusion-sim-record"
"$REPLAY" --config "$CFG" --candump "$W/rec/can.log" --gpio "$W/rec/gpio.log" --out-candump "$W/out.log" \
  --csv "$W/fused.csv" --quiet || fail "qfusion-replay"
python3 "$HERE/monitor_expect.py" "$W/out.log" "$W/fused.csv.shots.csv" > "$W/expect.txt" || fail "monitor_expect.py"
cat "$W/expect.txt"
ex() { sed -n "s/^$1=//p" "$W/expect.txt" | sed 's/[+.]/\\&/g'; }  # regex-quoted

SOCK=qfusion-monitor-test-$$
T="tmux -L $SOCK"
trap '$T kill-server 2>/dev/null' EXIT
$T -f /dev/null new-session -d -s mon -x 120 -y 40 \
  "cd '$W' && stty -g > stty.before; '$MON' --config '$CFG' --candump out.log --speed 4; echo monitor-exit=\$?; stty -g > stty.after; sleep 60" \
  || fail "tmux new-session"
screen() { $T capture-pane -p -t mon > "$W/screen.txt"; }
wait_screen() {  # wait_screen REGEX [TRIES of 0.2 s]
  for _ in $(seq "${2:-75}"); do
    screen
    grep -qE "$1" "$W/screen.txt" && return 0
    sleep 0.2
  done
  return 1
}
frames_shown() { sed -n 's/^frames \([0-9]*\) .*/\1/p' "$W/screen.txt"; }

# Pause mid-log: the counts hold while paused.
wait_screen '^frames [1-9]' || fail "no frames on screen"
$T send-keys -t mon Space
wait_screen 'PAUSED' 10 || fail "space did not pause"
a=$(frames_shown)
sleep 1
screen
b=$(frames_shown)
[ "$a" = "$b" ] && [ "$a" -lt "$(ex frames)" ] || fail "paused counts moved or log already over: $a -> $b"
$T send-keys -t mon Space
wait_screen 'END OF LOG' 60 || fail "the log did not play to its end after resuming"
sleep 0.6  # one more redraw after the last frame
screen
cp "$W/screen.txt" "$W/screen_end.txt"
cat "$W/screen.txt"
must() { grep -qE -- "$1" "$W/screen.txt" || fail "screen lacks /$1/"; }
must "^frames $(ex frames)  fused $(ex fused)  status frames $(( $(ex sets) * 4 ))  sets $(ex sets) "
must "^bad frames 0 "
must "^fused   accel $(ex accel) m/s\^2"
must "^        flags $(ex fused_flags) "
must "^status  health $(ex health) "
must "^        bias $(ex bias) m/s\^2  sigma $(ex bias_sigma) m/s\^2"
must "shots rejected $(ex shots_rejected)\$"
while IFS= read -r kv; do
  name=${kv%%:*} count=${kv##*:}
  must "^  $name +$count( |\$)"
done < <(sed -n 's/^decision_[a-z_]*=//p' "$W/expect.txt")
must "STALE  END OF LOG"

# Resize: too small, then back.
$T resize-window -t mon -x 60 -y 15
wait_screen 'terminal too small: 60x15' 20 || fail "no 'too small' line at 60x15"
$T resize-window -t mon -x 120 -y 40
wait_screen '^frames ' 20 || fail "screen not back at 120x40"

# q: a clean exit, the terminal as it was.
$T send-keys -t mon q
wait_screen '^monitor-exit=' 20 || fail "q did not end the monitor"
must '^monitor-exit=0$'
grep -q '^decisions' "$W/screen.txt" && fail "monitor screen left behind after exit"
for _ in $(seq 20); do [ -s "$W/stty.after" ] && break; sleep 0.1; done
cmp -s "$W/stty.before" "$W/stty.after" || fail "tty settings not restored: $(cat "$W/stty.before") vs $(cat "$W/stty.after")"

# Bad input: a fused frame with a wrong CRC and a garbage line, counted.
awk 'BEGIN { print "garbage line" }
     !done && $3 ~ /^200#/ { split($3, p, "#"); c = substr(p[2], 15, 2);
       $3 = "200#" substr(p[2], 1, 14) (c == "00" ? "01" : "00"); done = 1 } { print }' "$W/out.log" > "$W/bad.log"
"$MON" --config "$CFG" --candump "$W/bad.log" --no-ui --exit-at-end --speed 1000000 --dump "$W/dump.txt" \
  > /dev/null || fail "--no-ui run failed"
grep -qx 'bad_fused 1' "$W/dump.txt" && grep -qx 'source_errors 1' "$W/dump.txt" \
  && grep -qx "fused $(( $(ex fused) - 1 ))" "$W/dump.txt" || { cat "$W/dump.txt"; fail "bad frame / line not counted"; }
echo "PASS"
