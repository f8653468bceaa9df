#!/usr/bin/env bash
# The short soak of the normal test suite: 50 random scenarios, every invariant held; then a
# small soak in shards: merge, a killed shard that resumes, a missing shard, another soak.
set -euo pipefail
soak="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
"$soak" --runs 50 --seed 1000 --controllers servo --duration 15 --out "$out" --no-progress \
  > "$out/table.md" || fail "soak reported a breach, crash or hang: $(cat "$out/table.md")"
grep -Eq "^\| servo \| 50 \| 30000 \| 0 \| 0 \| [0-9]+ \| 0 \| 0 \|" "$out/table.md" || fail "unexpected table: $(cat "$out/table.md")"
[ "$(ls "$out/scenarios" | wc -l)" -eq 50 ] || fail "expected 50 replayable scenario files"
# The replay commands run as printed, from the soak's folder.
replay="$(grep -m1 -o "replay: \`[^\`]*" "$out/table.md" | sed 's/^replay: `//')"
case "$replay" in /*/follow_sim\ --scenario*) ;; *) fail "no runnable replay command: $replay" ;; esac
(cd "$out" && eval "$replay --no-plots" > /dev/null 2>&1) || fail "replay failed as printed: $replay"
[ -s "$out/runs/replay/summary.json" ] || fail "the replay wrote no summary"
grep -Eq "^\| servo \| [0-9.]+ % \| [0-9.]+ % \| [0-9.]+ % \| [0-9.]+ % \| [0-9]+ \| " "$out/table.md" \
  || fail "no three-way lost-time table: $(cat "$out/table.md")"
echo "follow_soak: 50 runs, all invariants held"

# Shards: 0/2 and 1/2 merged equal the unsharded soak byte for byte.
other_soak=(--runs 6 --duration 3 --controllers servo --no-progress)
small=("${other_soak[@]}" --seed 2000)
"$soak" "${small[@]}" --out "$out/full" > /dev/null 2>&1 || fail "unsharded small soak failed"
"$soak" "${small[@]}" --out "$out/s0" --shard 0/2 > /dev/null 2>&1 || fail "shard 0/2 failed"
[ "$(($(wc -l < "$out/s0/soak.csv") - 1))" -eq 3 ] || fail "shard 0/2 should hold seeds 2000, 2002, 2004"
# Shard 1/2 killed mid-run (its whole process group, as a batch scheduler does), then rerun: it
# resumes with the runs that had finished.
setsid "$soak" "${small[@]}" --out "$out/s1" --shard 1/2 --jobs 1 > /dev/null 2>&1 &
pid=$!
for ((i = 0; i < 600; ++i)); do
  compgen -G "$out/s1/runs/seed*/servo/outcome.json" > /dev/null && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.05
done
kill -TERM -- "-$pid" 2>/dev/null || fail "shard 1/2 ended before it could be killed"
wait "$pid" 2>/dev/null || true
for ((i = 0; i < 200; ++i)); do kill -0 -- "-$pid" 2>/dev/null || break; sleep 0.05; done
[ ! -e "$out/s1/soak.csv" ] || fail "a killed shard left a soak.csv"
"$soak" "${small[@]}" --out "$out/s1" --shard 1/2 > /dev/null 2> "$out/s1.log" || fail "rerun of shard 1/2 failed"
grep -Eq "3 in shard 1/2, [12] already done" "$out/s1.log" || fail "the rerun did not resume: $(cat "$out/s1.log")"
"$soak" "${small[@]}" --out "$out/merged" --merge "$out/s0/soak.csv,$out/s1/soak.csv" \
  > "$out/merged.stdout" 2>&1 || fail "merge failed: $(cat "$out/merged.stdout")"
for f in soak.csv soak.md; do cmp "$out/full/$f" "$out/merged/$f" || fail "merged $f differs from the unsharded soak"; done
cmp -s <(ls "$out/full/scenarios") <(ls "$out/merged/scenarios") || fail "merged soak lacks scenario files"
# A missing shard fails the merge, naming it; a shard of another soak is refused.
rc=0
"$soak" "${small[@]}" --out "$out/partial" --merge "$out/s0/soak.csv,$out/none/soak.csv" \
  > /dev/null 2> "$out/partial.log" || rc=$?
[ "$rc" -eq 1 ] || fail "merge without shard 1 should fail, rc $rc"
grep -q "missing shards 1 (of 2 merged): 3 seeds not in any shard file (2001, 2003, 2005)" \
  "$out/partial.log" || fail "missing shard not named: $(cat "$out/partial.log")"
[ ! -e "$out/partial/soak.csv" ] || fail "a failed merge left a soak.csv"
rc=0
"$soak" "${other_soak[@]}" --seed 2001 --out "$out/other" --merge "$out/s0/soak.csv,$out/s1/soak.csv" \
  > /dev/null 2> "$out/other.log" || rc=$?
[ "$rc" -eq 1 ] && grep -q "is not part of this soak" "$out/other.log" \
  || fail "shards of another soak were not refused: $(cat "$out/other.log")"
echo "follow_soak: shards merge byte-identical, a killed shard resumes, a missing shard is named"

# --set reaches every run (the summaries say so), the table and the replay commands carry it, a
# resumed soak with other overrides reruns, and a wrong key fails before any run, naming it.
set_soak=(--runs 2 --duration 2 --controllers servo --no-progress --seed 3000)
"$soak" "${set_soak[@]}" --set controller.lost_target.policy=sweep --out "$out/set" \
  > "$out/set.md" 2>&1 || fail "soak with --set failed: $(cat "$out/set.md")"
grep -q '^Every run with `--set controller.lost_target.policy=sweep`' "$out/set/soak.md" \
  || fail "soak.md does not name the override: $(head -3 "$out/set/soak.md")"
grep -q '"lost_policy": 1' "$out/set/runs/seed3000/servo/summary.json" \
  || fail "the run did not get the sweep policy (the default is predict)"
replay="$(grep -m1 -o "replay: \`[^\`]*" "$out/set/soak.md" | sed 's/^replay: `//')"
case "$replay" in *"--set controller.lost_target.policy=sweep --out"*) ;; *) fail "replay lacks --set: $replay" ;; esac
"$soak" "${set_soak[@]}" --set controller.lost_target.policy=hold --out "$out/set" \
  > /dev/null 2> "$out/set-hold.log" || fail "soak with another --set failed"
grep -q "2 to run" "$out/set-hold.log" || fail "other overrides did not rerun: $(cat "$out/set-hold.log")"
grep -q '"lost_policy": 0' "$out/set/runs/seed3000/servo/summary.json" || fail "the rerun kept the old policy"
rc=0
"$soak" "${set_soak[@]}" --set controller.lost_target.polcy=predict --out "$out/badset" \
  > /dev/null 2> "$out/badset.log" || rc=$?
[ "$rc" -eq 1 ] && grep -q "seed3000.yaml (--set): unknown key 'controller.lost_target.polcy'" "$out/badset.log" \
  || fail "a wrong --set was not refused by name (rc $rc): $(cat "$out/badset.log")"
[ ! -e "$out/badset" ] || fail "a refused --set left an output folder"
echo "follow_soak: --set reaches every run, the table and the replays; a wrong key is named"
