#!/usr/bin/env bash
# Static checks over the project's own sources: clang-tidy (the checks in .clang-tidy) and
# cppcheck (scripts/cppcheck-suppressions.txt lists the justified exceptions). Configures
# build-lint/ for its compile_commands.json (nothing is built), prints every finding and a
# summary, and exits 1 if either tool reports anything. docs/static-checks.md says why.
#
#   scripts/lint.sh [-j N] [--tidy-only | --cppcheck-only] [REGEX ...]
#
# -j N: parallel clang-tidy / cppcheck processes (default: nproc). REGEX: only the
# translation units whose absolute path matches one of them.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
build=build-lint
jobs=$(nproc)
run_tidy=1
run_cppcheck=1
filters=()
while (($#)); do
  case $1 in
    -j) jobs=$2; shift 2 ;;
    -j*) jobs=${1#-j}; shift ;;
    --tidy-only) run_cppcheck=0; shift ;;
    --cppcheck-only) run_tidy=0; shift ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    -*) echo "lint.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) filters+=("$1"); shift ;;
  esac
done
for tool in clang-tidy run-clang-tidy cppcheck cmake python3; do
  command -v "$tool" >/dev/null || { echo "lint.sh: '$tool' not found (apt-get install clang-tidy cppcheck)" >&2; exit 2; }
done

# The project's folders: a translation unit or header elsewhere is not ours to check.
project_re="^$root/(models|control|perception|sim|drivers|apps|bench|tests)/"
start_s=$(date +%s)

mkdir -p "$build"
cmake -S . -B "$build" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON -DCMAKE_BUILD_TYPE=Release \
  >"$build/configure.log" 2>&1 || { cat "$build/configure.log" >&2; exit 2; }

# The translation units to check: the database's, plus the libFuzzer targets, which only a
# Clang build configures (a GCC build's database lacks tests/fuzz/). Those get the union of the
# database's include paths and defines; -fsanitize=fuzzer is not needed to parse them.
python3 - "$build/compile_commands.json" "$build/lint_commands.json" "$root" "$project_re" \
  "${filters[@]}" <<'EOF'
import json, pathlib, re, shlex, sys
src, dst, root, project, *filters = sys.argv[1:]
db = json.load(open(src))
known = {pathlib.Path(e["directory"], e["file"]).resolve() for e in db}
flags, seen = ["-std=c++17", "-Wall", "-Wextra", "-Wpedantic"], set()
for e in db:
    args = e.get("arguments") or shlex.split(e["command"])
    i = 0
    while i < len(args):
        a = args[i]
        if a in ("-I", "-isystem", "-D") and i + 1 < len(args):
            flag, i = (a, args[i + 1]), i + 2
        elif a.startswith(("-I", "-D")) and len(a) > 2:
            flag, i = (a,), i + 1
        else:
            i += 1
            continue
        # A macro is defined once (the first target's value), a path included once.
        key = flag[-1].split("=")[0] if flag[0].startswith("-D") else flag
        if key not in seen:
            seen.add(key)
            flags += flag
extra = [{"directory": root, "file": str(f), "arguments": ["c++", *flags, "-c", str(f)]}
         for f in sorted(pathlib.Path(root).glob("tests/**/fuzz/*.cc")) if f.resolve() not in known]
keep = [e for e in db + extra
        if re.search(project, e["file"]) and (not filters or any(re.search(f, e["file"]) for f in filters))]
json.dump({"db": [e for e in keep if e in db], "extra": [e for e in keep if e not in db]},
          open(dst, "w"), indent=1)
EOF
units() {  # units db|extra|all: the absolute paths of the translation units to check
  python3 -c 'import json, sys; d = json.load(open(sys.argv[1]))
for e in (d["db"] + d["extra"] if sys.argv[2] == "all" else d[sys.argv[2]]): print(e["file"])' \
    "$build/lint_commands.json" "$1"
}
strip_colour() { sed 's/\x1b\[[0-9;]*m//g'; }

tidy_findings=0
tidy_rc=0
if ((run_tidy)); then
  tidy_log=$build/clang-tidy.log
  : >"$tidy_log"
  : >"$tidy_log.stderr"
  echo "== clang-tidy $(clang-tidy --version | sed -n 's/.*version \([0-9.]*\).*/\1/p'): $(units all | wc -l) translation units, -j$jobs"
  set +e
  mapfile -t db_units < <(units db)
  if ((${#db_units[@]})); then
    # The header filter, anchored at this checkout, overrides .clang-tidy's unanchored one.
    # run-clang-tidy takes regexes: each unit's path, escaped, anchored.
    mapfile -t unit_res < <(printf '%s\n' "${db_units[@]}" | sed 's/[][\.*^$+?(){}|]/\\&/g; s/^/^/; s/$/$/')
    run-clang-tidy -p "$build" -j "$jobs" -quiet -header-filter="$project_re" "${unit_res[@]}" \
      2>>"$tidy_log.stderr" | strip_colour >>"$tidy_log"
    tidy_rc=${PIPESTATUS[0]}
  fi
  while IFS= read -r unit; do
    mapfile -t args < <(python3 -c 'import json, sys
for e in json.load(open(sys.argv[1]))["extra"]:
    if e["file"] == sys.argv[2]: print("\n".join(e["arguments"][1:-2]))' "$build/lint_commands.json" "$unit")
    clang-tidy -quiet -header-filter="$project_re" "$unit" -- "${args[@]}" \
      2>>"$tidy_log.stderr" | strip_colour >>"$tidy_log"
    ((PIPESTATUS[0] == 0)) || tidy_rc=1
  done < <(units extra)
  set -e
  # One line per finding: a message that spans lines (clang-analyzer's) is joined up to its
  # [check] tag. A header's finding comes once per translation unit that includes it: sort -u.
  awk '/^\/[^ ]+:[0-9]+:[0-9]+: (warning|error): / { if (open) print line; open = 1; line = $0 }
       !/^\/[^ ]+:[0-9]+:[0-9]+: / && open { line = line " " $0 }
       open && /\]$/ { print line; open = 0 }
       END { if (open) print line }' "$tidy_log" | sed "s|^$root/||" | sort -u \
    >"$tidy_log.findings" || true
  tidy_findings=$(wc -l <"$tidy_log.findings")
  cat "$tidy_log.findings"
  if ((tidy_findings == 0 && tidy_rc != 0)); then
    # A failure without a finding (a crash, a missing tool): show the raw output.
    cat "$tidy_log" "$tidy_log.stderr" >&2
  fi
fi

cppcheck_findings=0
cppcheck_rc=0
if ((run_cppcheck)); then
  cc_dir=$build/cppcheck
  mkdir -p "$cc_dir/cache"
  # cppcheck 2.10 ignores --file-filter with --project, so it gets a database of exactly the
  # units to check.
  python3 -c 'import json, sys; d = json.load(open(sys.argv[1]))
json.dump(d["db"] + d["extra"], open(sys.argv[2], "w"), indent=1)' \
    "$build/lint_commands.json" "$cc_dir/compile_commands.json"
  echo "== cppcheck $(cppcheck --version | cut -d' ' -f2): $(units all | wc -l) translation units, -j$jobs"
  set +e
  # Third-party headers are -isystem in the database, which cppcheck does not open; the
  # googletest/opencv2/posix library files tell it what those APIs do instead.
  cppcheck --project="$cc_dir/compile_commands.json" --std=c++17 --language=c++ \
    --enable=warning,performance,portability,style \
    --library=googletest --library=opencv2 --library=posix \
    --suppressions-list=scripts/cppcheck-suppressions.txt --inline-suppr \
    --cppcheck-build-dir="$cc_dir/cache" -j "$jobs" -q --error-exitcode=1 \
    --template='{file}:{line}:{column}: {severity}: {message} [{id}]' \
    >"$cc_dir/cppcheck.stdout" 2>"$cc_dir/cppcheck.log"
  cppcheck_rc=$?
  set -e
  grep -E '^[^ ]+:[0-9]+:[0-9]+: [a-z]+: ' "$cc_dir/cppcheck.log" | sort -u >"$cc_dir/findings" || true
  cppcheck_findings=$(wc -l <"$cc_dir/findings")
  cat "$cc_dir/findings"
  if ((cppcheck_findings == 0 && cppcheck_rc != 0)); then cat "$cc_dir/cppcheck.log" >&2; fi
fi

echo "== summary ($(($(date +%s) - start_s)) s)"
if ((run_tidy)); then
  echo "clang-tidy: $tidy_findings finding(s), exit $tidy_rc"
  sed -E 's/.*\[([^]]+)\]$/\1/; s/,-warnings-as-errors//' "$build/clang-tidy.log.findings" \
    | sort | uniq -c | sort -rn | sed 's/^/  /'
fi
if ((run_cppcheck)); then
  echo "cppcheck:   $cppcheck_findings finding(s), exit $cppcheck_rc"
  sed -E 's/.*\[([^]]+)\]$/\1/' "$build/cppcheck/findings" | sort | uniq -c | sort -rn | sed 's/^/  /'
fi
if ((tidy_rc || cppcheck_rc || tidy_findings || cppcheck_findings)); then
  echo "lint: FAILED (logs: $build/clang-tidy.log, $build/cppcheck/cppcheck.log)"
  exit 1
fi
echo "lint: clean"
