#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 600) each, one after the other, from the
# seed corpora (written by `cargo run --release --example fuzz_seeds -- fuzz/corpus`),
# continuing past findings (fork mode); prints executions and findings per target.
# Findings land in fuzz/artifacts/<target>/; minimise them with `cargo fuzz tmin` and
# commit them under tests/fuzz/<target>/.
set -u
cd "$(dirname "$0")"
secs=${1:-600}
shift || true
targets=${*:-"scene_json script exr image depth_png npy ply npz mp4 http cases plan text_rules pcd"}
mkdir -p logs
for t in $targets; do
  mkdir -p corpus/$t artifacts/$t
  # The text rules are fed names and instructions up to past their limits.
  len=""; [ "$t" = text_rules ] && len="-max_len=20000"
  cargo +nightly fuzz run "$t" "corpus/$t" -- $len \
    -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 \
    -fork=1 -ignore_crashes=1 -ignore_ooms=1 -ignore_timeouts=1 \
    -artifact_prefix="artifacts/$t/" > "logs/$t.log" 2>&1
  execs=$(grep -oE '^#[0-9]+' "logs/$t.log" | tail -1 | tr -d '#')
  found=$(ls "artifacts/$t" | wc -l)
  echo "$t: ${execs:-?} executions in ${secs}s, $found findings, corpus $(ls corpus/$t | wc -l)"
done
