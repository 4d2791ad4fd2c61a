"""pathrl against SB3, pooled over peer-benchmark runs: medians and Mann-Whitney U tests.

    python benchmarks/peers_stats.py logs/official/peers5 logs/official/peers_ddpg_s5_9

Reads every ``<method>_s<seed>/result.json`` under the given ``pathrl.bench peers``
output directories and, for each algorithm, compares pathrl's runs with SB3's on
three numbers per run: the time to 99 % coverage (the first checkpoint at which the
reported policy reaches 99 % on the feasible-set grid), the frames collected when
that policy was snapshotted (learning per update: every method does the same
gradient steps per frame), and updates per second. Two-sided Mann-Whitney U (scipy).
A run that never reached 99 % counts as infinitely late.
"""

from __future__ import annotations

import json
import math
import statistics
import sys
from pathlib import Path

from scipy.stats import mannwhitneyu

from pathrl.peers.benchmark import frames_to, time_to


def runs(dirs: list[Path], method: str) -> list[dict]:
    out = {}
    for d in dirs:
        for f in sorted(d.glob(f"{method}_s*/result.json")):
            r = json.loads(f.read_text())
            t99, f99 = time_to(r, 99.0), frames_to(r, 99.0)
            out[r["seed"]] = {
                "t99": math.inf if t99 is None else t99,
                "f99": math.inf if f99 is None else f99,
                "ups": r["updates_per_s"],
            }
    return [out[s] for s in sorted(out)]


def main() -> None:
    dirs = [Path(a) for a in sys.argv[1:]] or [Path("logs/official/peers5")]
    for d in dirs:
        if not d.is_dir():
            raise SystemExit(f"error: {d}: not a directory of pathrl.bench peers output")
    print("| algorithm | runs (pathrl / SB3) | number | pathrl median | SB3 median | Mann-Whitney p |")
    print("|---|---|---|---|---|---|")
    for algo in ("ddpg", "td3"):
        mine, theirs = runs(dirs, f"pathrl-{algo}"), runs(dirs, f"sb3-{algo}")
        if not mine or not theirs:
            continue
        for key, name, fmt in (
            ("t99", "minutes to 99 %", "{:g}"),
            ("f99", "k-frames to 99 %", "{:.0f}"),
            ("ups", "updates/s", "{:.0f}"),
        ):
            x, y = [r[key] for r in mine], [r[key] for r in theirs]
            scale = 1e-3 if key == "f99" else 1.0
            p = mannwhitneyu(x, y, alternative="two-sided").pvalue
            print(
                f"| {algo} | {len(x)} / {len(y)} | {name} | {fmt.format(statistics.median(x) * scale)} | "
                f"{fmt.format(statistics.median(y) * scale)} | {p:.3f} |"
            )


if __name__ == "__main__":
    main()
