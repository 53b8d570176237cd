#!/usr/bin/env python3
"""Read a run's trace.parquet with pandas and with polars: no code of ours, trace.csv's columns.

    .venv/bin/python python_bridge/examples/read_trace.py [RUN_DIR]

RUN_DIR is a run made with `--trace-format parquet` or `both`. Without it, the example first makes
a 2 s pure run of the paper scenario with target/release/platoon (or $PLATOON_BIN) and
`--trace-format both` in a temporary folder. It prints each follower's max |spacing error| as
pandas and polars read it, and checks that both agree with each other and with trace.csv (when
the run has one). Exit 0 when they agree, 1 otherwise.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd
import polars as pl

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "sumo_scenarios" / "paper_straight" / "eps_0_1.toml"


def short_run(tmp: Path) -> Path:
    """A 2 s pure run of the paper scenario with both trace files, in `tmp`."""
    scenario = tmp / "short.toml"
    # The run and its objective windows cut to 2 s (a window outside the run is refused).
    text = (PAPER.read_text().replace("duration_s = 15.0", "duration_s = 2.0", 1)
            .replace("settle_window_s = [12.0, 15.0]", "settle_window_s = [1.0, 2.0]")
            .replace("windows_s = [[0.0, 15.0], [4.0, 6.0], [6.0, 12.0], [12.0, 15.0]]",
                     "windows_s = [[0.0, 2.0]]"))
    scenario.write_text(text)
    binary = os.environ.get("PLATOON_BIN", str(REPO / "target" / "release" / "platoon"))
    run = tmp / "run"
    done = subprocess.run(
        [binary, "sim", str(scenario), "--out", str(run), "--trace-format", "both",
         "--no-plots", "--quiet"],
        stdout=subprocess.DEVNULL,
    )
    # Exit 1: the run ended but missed its objectives, as 2 s may.
    if done.returncode not in (0, 1) or not (run / "trace.parquet").is_file():
        raise RuntimeError(f"{binary} sim exited {done.returncode} without a trace.parquet")
    return run


def peaks_pandas(path: Path) -> dict[int, float]:
    """Each follower's max |spacing_error_m|, with pandas (through pyarrow)."""
    d = pd.read_parquet(path)
    followers = d[d["vehicle"] > 0]
    out: dict[int, float] = {}
    for v in sorted(set(followers["vehicle"].tolist())):
        errors = followers.loc[followers["vehicle"] == v, "spacing_error_m"]
        out[int(v)] = float(errors.abs().max())
    return out


def peaks_polars(path: Path) -> dict[int, float]:
    """Each follower's max |spacing_error_m|, with polars."""
    peaks = (
        pl.read_parquet(path)
        .filter(pl.col("vehicle") > 0)
        .group_by("vehicle")
        .agg(pl.col("spacing_error_m").abs().max())
        .sort("vehicle")
    )
    return {int(v): float(e) for v, e in peaks.rows()}


def peaks_csv(path: Path) -> dict[int, float]:
    """Each follower's max |spacing_error_m|, from trace.csv."""
    out: dict[int, float] = {}
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            v, e = int(row["vehicle"]), row["spacing_error_m"]
            if v > 0 and e:
                out[v] = max(out.get(v, 0.0), abs(float(e)))
    return out


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(sys.argv[1]) if len(sys.argv) > 1 else short_run(Path(tmp))
        parquet = run / "trace.parquet"
        by_pandas, by_polars = peaks_pandas(parquet), peaks_polars(parquet)
        print("follower  max|e| pandas (m)  max|e| polars (m)")
        for v, e in by_pandas.items():
            print(f"{v:8d}  {e:17.6f}  {by_polars.get(v, float('nan')):17.6f}")
        if by_pandas != by_polars:
            print("pandas and polars disagree", file=sys.stderr)
            return 1
        trace_csv = run / "trace.csv"
        if trace_csv.is_file() and peaks_csv(trace_csv) != by_pandas:
            print(f"{parquet} and {trace_csv} disagree", file=sys.stderr)
            return 1
        if not by_pandas:
            print(f"{parquet} has no follower rows", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
