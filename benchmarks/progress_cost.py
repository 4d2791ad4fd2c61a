"""The progress bar's cost: the default run with ``logging.progress=true`` against ``false``, paired by seed.

    .venv/bin/python benchmarks/progress_cost.py [--seeds 4100 4101 4102 4103 4104] [--out DIR]

Each seed trains the default config twice, one run at a time, with only ``logging.progress`` different
(``python -m pathrl.train seed=S logging.progress=true|false hydra.run.dir=...``); the pair's order
alternates from seed to seed (true first, then false first), so that a drift of the machine's load
falls on both members alike. Both runs of a pair have stdout and stderr on a pseudo-terminal of 120
columns, so that ``true`` draws the tqdm bar (the costly case: a refresh at most every 0.1 s of the
run; off a terminal the run prints one line a periodic evaluation instead). The training seconds are
each run's ``time/elapsed_s`` at its last periodic evaluation (``metrics/scalars/time/elapsed_s.csv``);
the frames and the final coverage of the two members must agree (the bar changes nothing computed).
The 1-minute load average before each run is printed: on a shared machine other processes' work lands
on either member, and the spread of the pairs' differences is the measurement's noise.
"""

from __future__ import annotations

import argparse
import csv
import fcntl
import os
import pty
import select
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import termios
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYTHON = ROOT / ".venv" / "bin" / "python"


def run_on_a_terminal(args: list[str], timeout: float) -> tuple[int, bytes]:
    """Run ``args`` with stdout and stderr on a pseudo-terminal of 40 x 120; its exit status and output."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    proc = subprocess.Popen(args, cwd=ROOT, stdin=subprocess.DEVNULL, stdout=slave, stderr=slave)
    os.close(slave)
    out, deadline = bytearray(), time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.5)
            if ready:
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # the child closed the terminal
                    break
                if not chunk:
                    break
                out += chunk
            elif proc.poll() is not None:
                break
        else:
            proc.kill()
        return proc.wait(), bytes(out)
    finally:
        os.close(master)


def last_value(path: Path) -> tuple[int, float]:
    """The last ``step,value`` row of a metrics CSV."""
    rows = [r for r in csv.reader(path.read_text().splitlines()) if r and not r[0].startswith("step")]
    step, value = rows[-1][:2]
    return int(float(step)), float(value)


def one_run(seed: int, progress: bool, out: Path, timeout: float) -> dict:
    run = out / f"s{seed}_progress_{str(progress).lower()}"
    shutil.rmtree(run, ignore_errors=True)
    load = os.getloadavg()[0]
    cmd = [str(PYTHON), "-m", "pathrl.train", f"seed={seed}", f"logging.progress={str(progress).lower()}"]
    code, output = run_on_a_terminal([*cmd, f"hydra.run.dir={run}"], timeout)
    if code != 0:
        sys.exit(f"error: {' '.join(cmd)} ended with exit status {code}:\n{output.decode(errors='replace')[-2000:]}")
    scalars = run / "metrics" / "scalars"
    frames, elapsed = last_value(scalars / "time" / "elapsed_s.csv")
    _, final = last_value(scalars / "eval" / "final_coverage.csv")
    shutil.rmtree(run, ignore_errors=True)  # the default run's MCAP and buffer: tens of MB each
    return {"elapsed": elapsed, "frames": frames, "final": final, "load": load, "redraws": output.count(b"\r")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[4100, 4101, 4102, 4103, 4104])
    ap.add_argument("--out", type=Path, default=None, help="where the runs go (default: a temporary directory)")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds a run may take")
    a = ap.parse_args()
    out = a.out or Path(tempfile.mkdtemp(prefix="progress_cost_"))
    out.mkdir(parents=True, exist_ok=True)
    print(f"{os.cpu_count()} CPUs; runs in {out}; command: python -m pathrl.train seed=S logging.progress=true|false")
    header = (
        "| seed | order | frames | final coverage % | load (true, false) | bar redraws "
        "| training s, progress=true | training s, false | true - false (s) | (true - false) / false |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    diffs, ratios = [], []
    for i, seed in enumerate(a.seeds):
        order = (True, False) if i % 2 == 0 else (False, True)
        res = {p: one_run(seed, p, out, a.timeout) for p in order}
        on, off = res[True], res[False]
        if (on["frames"], on["final"]) != (off["frames"], off["final"]):
            sys.exit(f"error: seed {seed}: the two runs differ ({on} against {off}); the bar must change nothing")
        d = on["elapsed"] - off["elapsed"]
        diffs.append(d)
        ratios.append(d / off["elapsed"])
        print(
            f"| {seed} | {'true first' if order[0] else 'false first'} | {on['frames']:,} | {on['final']:.2f} "
            f"| {on['load']:.2f}, {off['load']:.2f} | {on['redraws']} | {on['elapsed']:.1f} | {off['elapsed']:.1f} "
            f"| {d:+.1f} | {100 * d / off['elapsed']:+.1f} % |",
            flush=True,
        )
    mean, med = statistics.mean(ratios), statistics.median(ratios)
    sd = statistics.stdev(ratios) if len(ratios) > 1 else float("nan")
    print(
        f"\nthe bar's cost: mean {100 * mean:+.2f} %, median {100 * med:+.2f} % of the training time "
        f"(spread of the pairs: sd {100 * sd:.2f} %; mean {statistics.mean(diffs):+.2f} s over {len(ratios)} seeds)"
    )


if __name__ == "__main__":
    main()
