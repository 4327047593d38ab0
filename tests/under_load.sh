#!/usr/bin/env bash
# The README's test command on a busy machine: a fresh clone of HEAD, three CPU-bound
# processes beside it, the command run as the README writes it, the result printed.
#
#   tests/under_load.sh [--burners N] [--runs K] [--keep]
#
# Not part of CI (it takes a fresh install and a full run per try): run it before you stop and
# put its result in the closing note. The burners are ended however the script ends.
set -euo pipefail

burners=3
runs=1
keep=0
while (($#)); do
    case "$1" in
        --burners) burners="$2"; shift 2 ;;
        --runs) runs="$2"; shift 2 ;;
        --keep) keep=1; shift ;;
        *) echo "under_load.sh: unknown option $1 (--burners N, --runs K, --keep)" >&2; exit 2 ;;
    esac
done

repo="$(cd "$(dirname "$0")/.." && pwd)"
# The test command is the README's own line, so this script cannot drift from it.
command="$(sed -n '/^# 2\. install and run the tests/{n;p;q}' "$repo/README.md")"
if [[ -z "$command" ]]; then
    echo "under_load.sh: no '# 2. install and run the tests' line in $repo/README.md" >&2
    exit 2
fi

work="$(mktemp -d "${TMPDIR:-/tmp}/inbetween-under-load.XXXXXX")"
pids=()
cleanup() {
    ((${#pids[@]})) && kill "${pids[@]}" 2>/dev/null || true
    wait 2>/dev/null || true
    ((keep)) || rm -rf "$work"
}
trap cleanup EXIT INT TERM

git clone -q "$repo" "$work/clone"
for _ in $(seq "$burners"); do
    python3 -c 'while True: pass' &
    pids+=($!)
done

echo "under_load.sh: $burners CPU burners beside: $command"
failed=0
for run in $(seq "$runs"); do
    start=$(date +%s)
    set +e
    (cd "$work/clone" && rm -rf .venv && bash -c "$command") >"$work/run$run.log" 2>&1
    code=$?
    set -e
    elapsed=$(($(date +%s) - start))
    summary="$(grep -E '^(=+ )?[0-9]+ (passed|failed)' "$work/run$run.log" | tail -1 || true)"
    load="$(cut -d' ' -f1-3 /proc/loadavg)"
    echo "run $run: exit $code in ${elapsed} s (load average $load): ${summary:-no summary line}"
    if ((code)); then
        failed=1
        grep -E '^(FAILED|ERROR) ' "$work/run$run.log" || tail -20 "$work/run$run.log"
    fi
done
((keep)) && echo "under_load.sh: logs kept in $work"
exit "$failed"
