#!/bin/bash
# The shipped NanoTrack fast graphs (assets/models/nanotrack-v*/nanotrack_*_fast.onnx) are exactly
# what scripts/rewrite_onnx_speed.py makes from the reference graphs next to them (Debian's
# python3-onnx); bad arguments give an error. Usage: fast_graphs_test.sh REPO_ROOT
set -euo pipefail
root=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
script=$root/scripts/rewrite_onnx_speed.py
for v in 1 2 3; do
  dir=$root/assets/models/nanotrack-v$v
  suffix=_sim
  [ "$v" = 3 ] && suffix=
  /usr/bin/python3 "$script" "$dir/nanotrack_backbone$suffix.onnx" "$work/backbone.onnx" \
    input=1,3,255,255 > "$work/log"
  /usr/bin/python3 "$script" "$dir/nanotrack_head$suffix.onnx" "$work/head.onnx" >> "$work/log"
  grep -q "depthwise 5x5 -> 4 x 3x3" "$work/log"
  cmp "$work/backbone.onnx" "$dir/nanotrack_backbone_fast.onnx"
  cmp "$work/head.onnx" "$dir/nanotrack_head_fast.onnx"
done
if /usr/bin/python3 "$script" "$root/assets/models/nanotrack-v3/nanotrack_head.onnx" \
     "$work/bad.onnx" input1 2> "$work/err"; then
  echo "a shape without '=' must fail" >&2
  exit 1
fi
grep -q "expected NAME=N,C,H,W" "$work/err"
[ ! -e "$work/bad.onnx" ]
echo "fast graphs reproduced"
