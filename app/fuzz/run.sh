#!/usr/bin/env bash
# Fuzzes the tutor's parsers (session scripts, Cypher, summaries, pose, keys
# and manifest TOML, the paper's pose JSON, the STT protocol, WAV headers)
# with `tutor bench fuzz`, a mutational fuzzer on the stable toolchain. Usage:
#   app/fuzz/run.sh [SECONDS] [TARGET...]
# SECONDS per target (default 600); targets: script cypher summary pose
# paper_pose keys manifest stt wav (default all, one after another). A crash,
# a hang or an abort leaves its input in fuzz-artifacts/<target>/ and fails.
set -euo pipefail
cd "$(dirname "$0")/../.."
secs="${1:-600}"
shift || true
args=(--seconds "$secs")
for t in "$@"; do args+=(--target "$t"); done
cargo build -q -p tutor-app
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
start=$(date +%s)
set +e
cargo run -q -p tutor-app -- bench fuzz "${args[@]}" | tee "$log"
rc=${PIPESTATUS[0]}
set -e
took=$(( $(date +%s) - start ))
# The totals from the bench's JSON line.
execs=$(grep '^{"bench":"fuzz"' "$log" | grep -o '"executions":[0-9]*' | head -1 | cut -d: -f2 || true)
if [ "$rc" -ne 0 ]; then
  echo "fuzz: FAILED after $took s (exit $rc); the input is in fuzz-artifacts/ (see above)" >&2
  exit "$rc"
fi
echo "fuzz: ran $took s, ${execs:-?} executions, with no crash"
