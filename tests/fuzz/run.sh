#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 60) each, from the seed
# corpora: problems/ and tests/urdf/ for the problem-file parser and the URDF
# importer, tests/mjcf/ and problems/ for the MJCF importer, the empty input
# for the QP step. New inputs go to
# ${CARGO_TARGET_DIR:-target}/fuzz-corpus/TARGET (kept between runs); a
# crash stops the run, its input in tests/fuzz/artifacts/TARGET/.
#
# Stable Rust works without a sanitizer (`-s none`, as here: trident has no
# unsafe code); with a nightly toolchain, `cargo +nightly fuzz run --fuzz-dir
# tests/fuzz TARGET` adds AddressSanitizer.
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-60}
# FUZZ_FLAGS go to cargo fuzz; CI sets --dev, a build of less optimisation
# (see tests/fuzz/Cargo.toml).
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked --quiet
corpus=${CARGO_TARGET_DIR:-target}/fuzz-corpus
# One target a core: libFuzzer runs on one thread, so the targets run side by side.
fuzz() {
  local target=$1 seeds log runs
  case $target in
    problem_file | urdf) seeds=(problems tests/urdf) ;;
    mjcf) seeds=(tests/mjcf problems) ;;
    qp_step) seeds=() ;;
  esac
  mkdir -p "$corpus/$target"
  log=$corpus/$target.log
  # 16 codegen units: the same CPU time as one (8 min here), but spread over the cores.
  if ! cargo fuzz run ${FUZZ_FLAGS:-} --fuzz-dir tests/fuzz -s none --codegen-units 16 "$target" "$corpus/$target" "${seeds[@]}" -- \
      -max_total_time="$seconds" -max_len=65536 -timeout=10 -print_final_stats=1 >"$log" 2>&1; then
    tail -40 "$log" >&2
    echo "fuzz $target: crashed; the input is in tests/fuzz/artifacts/$target/" >&2
    return 1
  fi
  runs=$(sed -n 's/^Done \([0-9]*\) runs in \([0-9]*\) second.*/\1 runs in \2 s/p' "$log")
  echo "fuzz $target: $runs, no crash"
}
# Built once before any runs, so that the runs do not wait on each other's build.
cargo fuzz build ${FUZZ_FLAGS:-} --fuzz-dir tests/fuzz -s none --codegen-units 16 >/dev/null
cores=$(nproc 2>/dev/null || echo 1)
failed=$corpus/failed
mkdir -p "$corpus" && rm -f "$failed"
for target in problem_file urdf mjcf qp_step; do
  while [ "$(jobs -rp | wc -l)" -ge "$cores" ]; do wait -n || :; done
  { fuzz "$target" || echo "$target" >>"$failed"; } &
done
wait
[ ! -e "$failed" ]
