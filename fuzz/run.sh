#!/bin/sh
# Runs one fuzz target for SECONDS seconds with one worker: ./run.sh TARGET SECONDS
# (build first: CARGO_TARGET_DIR=/work/target-fuzz cargo +nightly fuzz build -O -a).
# Seeds: python3 seed.py (the spec targets), python3 mavlink_seeds.py (guard_frames).
set -eu
t=$1; secs=$2
cd "$(dirname "$0")"
B=${CARGO_TARGET_DIR:-/work/target-fuzz}/x86_64-unknown-linux-gnu/release
case $t in
  check_str) dict=gr1.dict; len=4096 ;;
  slugs_import) dict=slugs.dict; len=4096 ;;
  solve_small) dict=all.dict; len=1024 ;;
  print_roundtrip) dict=all.dict; len=4096 ;;
  spectra_import) dict=spectra.dict; len=4096 ;;
  guard_frames) dict=mavlink.dict; len=4096 ;;
  *) echo "unknown target $t" >&2; exit 2 ;;
esac
mkdir -p corpus/$t artifacts/$t
exec "$B/$t" -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
  -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -max_len=$len \
  -dict=$dict -artifact_prefix=artifacts/$t/ corpus/$t seeds/$t
