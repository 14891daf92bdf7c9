"""Prints criterion's median of every bench run so far (target/criterion)."""
import glob
import json

for path in sorted(glob.glob("target/criterion/*/new/estimates.json")):
    name = path.split("/")[2]
    with open(path) as f:
        median_ns = json.load(f)["median"]["point_estimate"]
    print(f"{name:50s} {median_ns / 1e3:9.2f} us")
