"""Prints criterion's median of every bench run so far, by bench name.

Reads $CARGO_TARGET_DIR/criterion (default target/criterion)."""
import glob
import json
import os

root = os.path.join(os.environ.get("CARGO_TARGET_DIR", "target"), "criterion")
rows = []
for path in glob.glob(os.path.join(root, "**", "new", "estimates.json"), recursive=True):
    folder = os.path.dirname(path)
    with open(os.path.join(folder, "benchmark.json")) as f:
        name = json.load(f)["full_id"]
    with open(path) as f:
        median_ns = json.load(f)["median"]["point_estimate"]
    rows.append((name, median_ns))
for name, median_ns in sorted(rows):
    print(f"{name:55s} {median_ns / 1e3:9.2f} us")
