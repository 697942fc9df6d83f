#!/usr/bin/env python3
"""Inclination error of the replayed chain against the simulator's truth.

Usage: scripts/gamma-error.py DATASET [SKIP_S]
Replays every simulated recording of DATASET with `target/release/dimrad
replay --json` and compares each frame's gamma with truth.jsonl; prints the
mean absolute error and the bias in degrees, over all frames and over the
frames after the first SKIP_S seconds (default 1.0: the filter's start-up).
"""
import glob
import json
import subprocess
import sys


def main():
    dataset = sys.argv[1]
    skip_s = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
    errors, settled = [], []
    for recording in sorted(glob.glob(f"{dataset}/**/truth.jsonl", recursive=True)):
        directory = recording[: -len("truth.jsonl")]
        truth = [json.loads(line) for line in open(recording)]
        replay = subprocess.run(
            ["target/release/dimrad", "replay", directory, "--json"],
            capture_output=True, text=True, check=True,
        ).stdout.splitlines()
        for line in replay[:-1]:
            frame = json.loads(line)
            if frame["gamma_deg"] is None:
                continue
            error = frame["gamma_deg"] - truth[frame["frame"]]["gamma_deg"]
            errors.append(error)
            if frame["t_s"] >= skip_s:
                settled.append(error)
    if not errors:
        sys.exit(f"{dataset}: no simulated recording with truth.jsonl and IMU")
    mae = lambda values: sum(abs(v) for v in values) / len(values)
    bias = lambda values: sum(values) / len(values)
    print(f"all frames: MAE {mae(errors):.2f} deg, bias {bias(errors):+.2f} deg, n {len(errors)}")
    if settled:
        print(f"after {skip_s} s: MAE {mae(settled):.2f} deg, bias {bias(settled):+.2f} deg, n {len(settled)}")


if __name__ == "__main__":
    main()
