#!/usr/bin/env bash
# End-to-end check of follow_track and follow_eval on a small OTB folder rendered by follow_bench:
# boxes.csv format, --init and detector start, byte-identical reruns, metrics in range, and clear
# errors (non-zero exit, no crash) for bad input.
set -euo pipefail
bin="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
frames=12

"$bin/follow_bench" --write-only --write "$out/otb" --frames "$frames" --sequences scale_change \
  || fail "follow_bench could not write the OTB folder"
seq="$out/otb/scale_change"
gt="$seq/groundtruth_rect.txt"
[ "$(ls "$seq/img" | wc -l)" -eq "$frames" ] || fail "expected $frames images in $seq/img"
[ "$(wc -l < "$gt")" -eq "$frames" ] || fail "expected $frames ground-truth boxes"

# boxes.csv: the exact header, one row per frame numbered from 1, numeric box and score, a known
# state. $1: the file, $2: the state the first row must have.
check_boxes() {
  local file="$1" first_state="$2"
  [ "$(head -1 "$file")" = "frame,x,y,w,h,score,state" ] || fail "$file: wrong header"
  [ "$(($(wc -l < "$file") - 1))" -eq "$frames" ] || fail "$file: expected $frames rows"
  awk -F, -v first="$first_state" '
    NR == 1 { next }
    NF != 7 { print FILENAME ":" NR ": expected 7 fields"; exit 1 }
    $1 != NR - 1 { print FILENAME ":" NR ": frame " $1 ", expected " NR - 1; exit 1 }
    {
      for (i = 2; i <= 6; ++i) {
        if ($i !~ /^-?[0-9]+(\.[0-9]+)?(e[-+]?[0-9]+)?$/) {
          print FILENAME ":" NR ": field " i " is not a number: " $i; exit 1
        }
      }
      if ($6 < 0 || $6 > 1) { print FILENAME ":" NR ": score outside [0, 1]"; exit 1 }
      if ($7 !~ /^(detecting|tracking|failed|recovered)$/) {
        print FILENAME ":" NR ": unknown state " $7; exit 1
      }
      if (NR == 2 && $7 != first) { print FILENAME ": first state " $7 ", expected " first; exit 1 }
      if ($7 != "detecting" && !($4 > 0 && $5 > 0)) {
        print FILENAME ":" NR ": a tracked frame needs a positive box"; exit 1
      }
    }' "$file" || fail "$file: bad row"
}

# With --init (the first ground-truth box) the tracker starts on frame 1.
init="$(head -1 "$gt")"
"$bin/follow_track" --input "$seq" --init "$init" --out "$out/init" >/dev/null \
  || fail "follow_track --init failed"
check_boxes "$out/init/boxes.csv" tracking
[ -s "$out/init/summary.json" ] || fail "follow_track wrote no summary.json"
"$bin/follow_track" --input "$seq" --init "$init" --out "$out/init2" >/dev/null
cmp -s "$out/init/boxes.csv" "$out/init2/boxes.csv" || fail "boxes.csv differs between identical runs"

# Without --init the detector's start rule needs three stable detections first.
"$bin/follow_track" --input "$seq" --out "$out/detect" >/dev/null || fail "follow_track (detector start) failed"
check_boxes "$out/detect/boxes.csv" detecting
detecting=$(grep -c ',detecting$' "$out/detect/boxes.csv" || true)
[ "$detecting" -ge 2 ] && [ "$detecting" -le 6 ] \
  || fail "expected the track to start after 2 to 6 detecting frames, got $detecting"

# follow_eval: per-sequence and overall lines with AUC and precision in range.
# $1: follow_eval output, $2: the least AUC and precision expected.
check_eval() {
  awk -v least="$2" '
    /AUC/ {
      for (i = 1; i < NF; ++i) {
        if ($i == "AUC") auc = $(i + 1)
        if ($i == "P@20px") p = $(i + 1)
        if ($i == "frames") n = $(i + 1)
      }
      if (!(auc >= least && auc <= 1 && p >= least && p <= 1)) {
        print "AUC " auc " / precision " p " outside [" least ", 1]: " $0; exit 1
      }
      if (n != '"$frames"') { print "frames " n ", expected '"$frames"'"; exit 1 }
      lines++
    }
    END { if (lines < 2) { print "expected a sequence line and an ALL line"; exit 1 } }' <<< "$1"
}
eval_init="$("$bin/follow_eval" --pred "$out/init/boxes.csv" --gt "$gt" --curve "$out/curve.csv")" \
  || fail "follow_eval failed"
check_eval "$eval_init" 0.5 || fail "follow_eval (--init run): $eval_init"
echo "$eval_init" | grep -q '^ALL ' || fail "follow_eval printed no ALL line"
[ "$(head -1 "$out/curve.csv")" = "threshold,success" ] || fail "curve.csv: wrong header"
[ "$(($(wc -l < "$out/curve.csv") - 1))" -eq 21 ] || fail "curve.csv: expected 21 thresholds"
eval_detect="$("$bin/follow_eval" --pred "$out/detect/boxes.csv" --gt "$gt")" \
  || fail "follow_eval (detector start) failed"
check_eval "$eval_detect" 0.0 || fail "follow_eval (detector start): $eval_detect"
# Folder mode: DIR_pred/SEQ/boxes.csv against DIR_gt/SEQ/groundtruth_rect.txt.
mkdir -p "$out/pred/scale_change"
cp "$out/init/boxes.csv" "$out/pred/scale_change/"
eval_dir="$("$bin/follow_eval" --pred "$out/pred" --gt "$out/otb")" || fail "follow_eval on folders failed"
echo "$eval_dir" | grep -q '^scale_change ' || fail "folder mode printed no scale_change line"
check_eval "$eval_dir" 0.5 || fail "follow_eval (folders): $eval_dir"

# Bad input: a clear message and exit status 1 (a crash would be 128 + signal).
# $1: the expected message, then the command.
expect_error() {
  local want="$1"
  shift
  local rc=0
  "$@" >"$out/stdout.txt" 2>"$out/err.txt" || rc=$?
  [ "$rc" -eq 1 ] || fail "'$*' exited with $rc, expected 1: $(cat "$out/err.txt")"
  grep -qF -- "$want" "$out/err.txt" || fail "'$*': expected '$want' in: $(cat "$out/err.txt")"
}
mkdir -p "$out/empty"
expect_error "does not exist" "$bin/follow_track" --input "$out/missing" --out "$out/e1"
expect_error "no images in folder" "$bin/follow_track" --input "$out/empty" --out "$out/e2"
expect_error "--init expects x,y,w,h" "$bin/follow_track" --input "$seq" --init 1,2,3 --out "$out/e3"
expect_error "--init expects x,y,w,h" "$bin/follow_track" --input "$seq" --init a,b,c,d --out "$out/e4"
expect_error "positive width and height" "$bin/follow_track" --input "$seq" --init 10,10,0,40 --out "$out/e5"
expect_error "outside the image" "$bin/follow_track" --input "$seq" --init 5000,10,20,40 --out "$out/e6"
expect_error "cannot open box file" "$bin/follow_eval" --pred "$out/init/boxes.csv" --gt "$out/missing.txt"
expect_error "cannot open predictions" "$bin/follow_eval" --pred "$out/missing.csv" --gt "$gt"
printf 'frame,x,y,w,h,score,state\n1,2,3\n' > "$out/short.csv"
expect_error "short.csv:2" "$bin/follow_eval" --pred "$out/short.csv" --gt "$gt"
printf 'frame,x,y,w,h,score,state\n1,a,3,4,5,1,tracking\n' > "$out/nan.csv"
expect_error "nan.csv:2" "$bin/follow_eval" --pred "$out/nan.csv" --gt "$gt"
# Tracker configurations and backbones by name (perception/README.md).
"$bin/follow_track" --input "$seq" --init "$init" --out "$out/v3" --config plain --backbone v3 \
  >/dev/null || fail "follow_track --config plain --backbone v3 failed"
check_boxes "$out/v3/boxes.csv" tracking
grep -q '"backbone": "v3"' "$out/v3/summary.json" || fail "summary.json does not name backbone v3"
grep -q '"graph": "fast"' "$out/v3/summary.json" || fail "summary.json does not name the fast graph"
grep -q '"config": "plain"' "$out/v3/summary.json" || fail "summary.json does not name the config"
eval_v3="$("$bin/follow_eval" --pred "$out/v3/boxes.csv" --gt "$gt")" || fail "follow_eval (v3) failed"
check_eval "$eval_v3" 0.5 || fail "follow_eval (plain v3): $eval_v3"

# A frame in the failure state is no box: all rows failed scores 0.
awk -F, 'BEGIN { OFS = "," } NR == 1 { print; next } { $7 = "failed"; print }' \
  "$out/init/boxes.csv" > "$out/failed.csv"
eval_failed="$("$bin/follow_eval" --pred "$out/failed.csv" --gt "$gt")" || fail "follow_eval (failed rows)"
echo "$eval_failed" | grep -q 'ALL .*AUC 0.000  P@20px 0.000' \
  || fail "failed rows must count as misses: $eval_failed"

# follow_bench's real-video mode on a video and MOT file made from the rendered sequence
# (1-based MOT boxes; a second, unscored walker row on frame 3).
"$bin/follow_track" --input "$seq" --init "$init" --out "$out/vid" --video "$out/clip.avi" \
  >/dev/null || fail "follow_track could not write the clip"
awk -F, '{ printf "%d,7,%.3f,%.3f,%.3f,%.3f,1,-1,-1,-1\n", NR, $1 + 1, $2 + 1, $3, $4 }' "$gt" \
  > "$out/mot.txt"
echo "3,8,1,1,10,20,0,-1,-1,-1" >> "$out/mot.txt"
"$bin/follow_bench" --mot "$out/mot.txt" --video "$out/clip.avi" --ids 7 --config plain \
  --config default,backbone=v2 --json "$out/real.json" > "$out/real.md" \
  || fail "follow_bench real-video mode failed: $(cat "$out/real.md")"
grep -q '^| `plain` | ' "$out/real.md" || fail "real-video table has no plain row: $(cat "$out/real.md")"
/usr/bin/python3 - "$out/real.json" <<'PY' || fail "real-video JSON: $(cat "$out/real.json")"
import json, sys
rows = json.load(open(sys.argv[1]))
assert [r["config"] for r in rows] == ["plain", "default,backbone=v2"], rows
for r in rows:
    s = r["sequences"][0]
    assert s["id"] == 7 and s["scored_frames"] == 11, s  # frame 1 is the initialisation
    assert 0.5 <= r["mean_auc"] <= 1 and 0 <= r["mean_precision_20px"] <= 1, r
    assert r["track_ms_per_frame_cpu"] > 0, r
PY
expect_error "unknown key 'speed'" "$bin/follow_bench" --mot "$out/mot.txt" --video "$out/clip.avi" \
  --config plain,speed=2
expect_error "needs both --mot and --video" "$bin/follow_bench" --mot "$out/mot.txt"
expect_error "no rows for id 99" "$bin/follow_bench" --mot "$out/mot.txt" --video "$out/clip.avi" \
  --ids 99 --json "$out/nothing.json"
[ ! -e "$out/nothing.json" ] || fail "a failed run must not leave a JSON"
expect_error "unknown key 'speed'" "$bin/follow_track" --input "$seq" --init "$init" \
  --config plain,speed=2 --out "$out/e7"
[ ! -e "$out/e7" ] || fail "a bad --config must fail before any output is written"

echo "follow_track / follow_eval end-to-end: all checks passed"
