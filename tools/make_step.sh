#!/usr/bin/env bash
# One quiet step of the Makefile:  tools/make_step.sh LOG DESCRIPTION COMMAND [ARG...]
#
# Prints DESCRIPTION, runs COMMAND with all of its output (stdout and stderr) in LOG, then prints
# how long it took. On a failure it says where LOG is, shows its last lines and exits with
# COMMAND's status. VERBOSE=1 also shows the output as it comes (for CI logs and debugging).
set -uo pipefail
log=$1 description=$2
shift 2
tail_lines=${MAKE_STEP_TAIL_LINES:-25}
mkdir -p "$(dirname "$log")"
start=$SECONDS
if [ "${VERBOSE:-0}" = 1 ]; then
    echo "$description (output also in $log)"
    "$@" 2>&1 | tee "$log"
    status=${PIPESTATUS[0]}
else
    printf '%s ... ' "$description"
    "$@" >"$log" 2>&1
    status=$?
fi
elapsed=$((SECONDS - start))
if [ "$status" -eq 0 ]; then
    echo "done in ${elapsed} s"
    exit 0
fi
echo "FAILED after ${elapsed} s (exit status $status)"
echo "  full output: $log; its last $tail_lines lines:"
tail -n "$tail_lines" "$log" | sed 's/^/  | /'
exit "$status"
