#!/usr/bin/env bash
# Kills a real-model session with SIGKILL at 20 random moments (or $1) and
# checks after each that every turn it reported is on disk, that
# `tutor memory check` finds no damage, and that the next session in the same
# home finishes. Prints the seed; TUTOR_KILL_SEED=<seed> repeats the points.
# Usage: tests/kill9.sh [POINTS]
set -euo pipefail
cd "$(dirname "$0")/.."
export TUTOR_KILL_POINTS="${1:-20}"
cargo build -q -p tutor-app
cargo test -q -p tutor-e2e --test crash -- --nocapture 2>&1 | grep -E "kill|turns|test result|panicked|assert"
