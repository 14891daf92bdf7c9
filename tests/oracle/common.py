"""What both oracle scripts share: calling trident, comparing numbers, the
verdict. Imported by `pinocchio_check.py` and `mujoco_check.py`, run from
the repository root."""

import json
import os
import subprocess

import numpy as np

TRIDENT = os.environ.get("TRIDENT", "target/release/trident")
CONFIGURATIONS = 10
TOLERANCE = 1e-9


def trident(*args):
    """`trident ARGS --json`, parsed; its error line when it fails."""
    out = subprocess.run([TRIDENT, *args, "--json"], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"trident {' '.join(args)} failed: {out.stderr.strip()}")
    return json.loads(out.stdout)


def numbers(v):
    """A vector as a command-line list, each number to the last bit."""
    return ",".join(repr(float(x)) for x in v)


def relative(a, b):
    """max |a − b| / (1 + |b|) over the entries, b the oracle's."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"shapes differ: {a.shape} and {b.shape}"
    return float(np.max(np.abs(a - b) / (1.0 + np.abs(b)))) if a.size else 0.0


def verdict(worst):
    """The exit status: 1 when the worst difference exceeds TOLERANCE."""
    if worst > TOLERANCE:
        print(f"FAILED: a difference of {worst:.2e} exceeds {TOLERANCE:.0e}")
        return 1
    print(f"all within {TOLERANCE:.0e}")
    return 0
