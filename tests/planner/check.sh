#!/usr/bin/env bash
# A planner crate outside the repository, depending on trident's core alone
# (default features off): the README's planner example is its main. Checks
# that its dependency tree has none of the outer layers' crates, then runs it
# (the example asserts what it tracks and that the bounds hold).
#
# Usage: tests/planner/check.sh [DIR]   (DIR: where to write the crate; a
# temporary folder by default). It builds in release into the repository's
# target folder ($CARGO_TARGET_DIR if set), so the dependencies the tests
# built are reused: the core's features leave theirs unchanged.
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
dir="${1:-$(mktemp -d)}"
target="$(realpath -m "${CARGO_TARGET_DIR:-$repo/target}")"
mkdir -p "$dir/src"
cat >"$dir/Cargo.toml" <<TOML
[package]
name = "planner"
version = "0.0.0"
edition = "2021"
publish = false

[dependencies]
trident = { package = "trident-ik", path = "$repo", default-features = false }

[workspace]
TOML
# The same versions as the repository's build.
cp "$repo/Cargo.lock" "$dir/Cargo.lock"
# The rust block after the README's marker, its hidden lines (`# `) shown.
{
  echo 'fn main() -> Result<(), trident::Error> {'
  awk '/<!-- planner example/ { on = 1; next }
       on && /^```rust/ { inside = 1; next }
       inside && /^```/ { exit }
       inside { print }' "$repo/README.md" | sed 's/^# //'
  echo '}'
} >"$dir/src/main.rs"
grep -q 'QpResolver' "$dir/src/main.rs" || { echo "planner: no example found after the README's marker" >&2; exit 1; }

cd "$dir"
# (serde_json stays: clarabel 0.11 does not build without its default "serde".)
tree=$(cargo tree --quiet -e normal --prefix none --target all)
outer=$(echo "$tree" | awk '{print $1}' | grep -xE 'toml|serde_path_to_error|urdf-rs|xml-rs|serde-xml-rs|clap|plotters|indicatif|rayon|cpu-time' | sort -u || true)
if [ -n "$outer" ]; then
  echo "planner: the core pulls in $(echo $outer | tr ' ' ',')" >&2
  exit 1
fi
echo "planner: $(echo "$tree" | awk '{print $1}' | sort -u | wc -l) crates, none of the outer layers'"
CARGO_TARGET_DIR="$target" cargo run --release --quiet
echo "planner: the README's example ran on the core alone"
