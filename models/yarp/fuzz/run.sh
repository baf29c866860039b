#!/usr/bin/env bash
# Fuzzes the Bottle parsers (binary, both dialects, streaming, and text) with
# cargo fuzz on the nightly toolchain. Usage: models/yarp/fuzz/run.sh [SECONDS]
# (default 600). A crash leaves its input in artifacts/bottle/ and fails.
set -euo pipefail
cd "$(dirname "$0")"
secs="${1:-600}"
command -v cargo-fuzz >/dev/null 2>&1 || cargo install --locked cargo-fuzz
rustup toolchain list | grep -q nightly || { echo "fuzz: needs the nightly toolchain (rustup toolchain install nightly)" >&2; exit 1; }
mkdir -p corpus/bottle
# Seeds: the bytes `yarp write` sent (../shared/reference/yarp.md) and a text line.
printf '\x00\x01\x00\x00\x02\x00\x00\x00\x04\x00\x00\x00\x05\x00\x00\x00hello\x01\x00\x00\x00\x2a\x00\x00\x00' > corpus/bottle/seed-binary
printf 'ctpq time 1.5 off 0 pos (-30.0 20.0 0.0 45.0) "two words" [ok] {1 2}' > corpus/bottle/seed-text
start=$(date +%s)
cargo +nightly fuzz run bottle corpus/bottle -- -max_total_time="$secs" -rss_limit_mb=2048 2>&1 | grep -v "^#[0-9]" | tail -40
echo "fuzz: bottle ran $(( $(date +%s) - start )) s with no crash"
