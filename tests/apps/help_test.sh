#!/usr/bin/env bash
# --help of every program apps/ builds (and of each subcommand), one row each: it exits 0, its
# last line names the required flags ("Required: --a, --b" or "Required: none") and agrees with
# the REQUIRED marks, and every option that takes a value shows its default: "=VALUE" after its
# type, REQUIRED, or "(default: ...)" in words in its description. A new option without one, or
# a new program missing from this table, fails the test. Takes a fraction of a second.
# Usage: help_test.sh BIN_DIR APPS_SOURCE_DIR
set -uo pipefail
bin="$1"
apps_src="$2"
failures=0
checked=0
fail() { echo "FAIL $*" >&2; failures=$((failures + 1)); }

programs=(follow_sim follow_compare follow_tune follow_soak follow_robot follow_faults follow_track
          follow_eval follow_bench dxl_tool dxl_bus_emulator calibrate_tilt)

# Every executable apps/ builds must be in the table.
while read -r built; do
  found=0
  for p in "${programs[@]}"; do [ "$p" = "$built" ] && found=1; done
  [ "$found" -eq 1 ] || fail "$built: built by apps/ but missing from this test's table"
done < <(grep -rhoE "add_executable\(\s*[A-Za-z0-9_]+" --include=CMakeLists.txt "$apps_src" |
         sed -E 's/add_executable\(\s*//')

# check_help NAME COMMAND...: one program's (or subcommand's) --help.
check_help() {
  local name="$1"
  shift
  local rc=0
  text="$("$@" --help 2>&1)" || rc=$?  # global: the caller lists subcommands from it
  if [ "$rc" -ne 0 ]; then
    fail "$name --help: exit $rc"
    return
  fi
  # CLI11 prints each option as a 30-column head (names, TYPE[:validator][=default] [REQUIRED])
  # and its description from column 31, or on the next line when the head is wider.
  local problems
  problems="$(awk '
    # An entry line is resolved once the next line shows whether its description follows on
    # a line of its own (then the whole line is the head).
    function resolve(own_line) {
      if (pending == "") return
      if (!own_line && length(pending) > 30 && substr(pending, 30, 1) == " " &&
          substr(pending, 31, 1) != " ") {
        head = substr(pending, 1, 29); desc = substr(pending, 31)
      } else {
        head = pending; desc = ""
      }
      sub(/^ +/, "", head)
      pending = ""
    }
    function flush() {
      resolve(0)
      if (head == "") return
      n = split(head, tok, " ")
      opt = tok[1]
      if (head ~ / REQUIRED( |$)/) marked[opt] = 1
      # A value-taking option: its second token is a type (TEXT, INT, FLOAT:..., UINT=...).
      takes_value = (n >= 2 && tok[2] ~ /^[A-Z]+([:=]|$)/)
      shown = (head ~ /[^<>]=[^ ]/ || head ~ / REQUIRED( |$)/ || desc ~ /default: /)
      if (takes_value && !shown) print "no default shown: " opt
      head = ""; desc = ""
    }
    /^Options:$/ || /^Positionals:$/ { flush(); in_opts = 1; next }
    /^Subcommands:$/ { flush(); in_opts = 0; next }
    /^[^ ]/ { flush(); in_opts = 0; if ($0 ~ /^Required: /) required = $0; next }
    /^$/ { flush(); next }
    in_opts && /^                              / { resolve(1); desc = desc " " substr($0, 31); next }
    in_opts && /^  [^ ]/ { flush(); pending = $0; next }
    END {
      flush()
      if (required == "") { print "no \"Required: ...\" line"; exit }
      listed = substr(required, 11)
      if (listed != "none") {
        k = split(listed, names, ", ")
        for (i = 1; i <= k; ++i) {
          in_line[names[i]] = 1
          if (!(names[i] in marked)) print "Required line names " names[i] ", not marked REQUIRED"
        }
      }
      for (o in marked) if (!(o in in_line)) print o " is REQUIRED but not on the Required line"
    }' <<< "$text")"
  if [ -n "$problems" ]; then
    while read -r line; do fail "$name --help: $line"; done <<< "$problems"
  fi
  # The last line is the Required line.
  tail -n 1 <<< "$text" | grep -Eq "^Required: " || fail "$name --help: the last line is not \"Required: ...\""
}

for p in "${programs[@]}"; do
  if [ ! -x "$bin/$p" ]; then
    fail "$p: not built in $bin"
    continue
  fi
  check_help "$p" "$bin/$p"
  # Subcommands, listed under "Subcommands:" in the program's help.
  subs="$(awk '/^Subcommands:$/ {s = 1; next} /^[^ ]/ {s = 0} s && /^  [a-z]/ {print $1}' <<< "$text")"
  checked=$((checked + 1))
  for sub in $subs; do check_help "$p $sub" "$bin/$p" "$sub"; checked=$((checked + 1)); done
done

[ "$failures" -eq 0 ] || { echo "$failures --help check(s) failed" >&2; exit 1; }
echo "--help of ${#programs[@]} programs and their subcommands ($checked in all): required flags named, every default shown"
