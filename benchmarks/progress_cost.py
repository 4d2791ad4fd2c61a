"""The progress bar's cost: the default run with ``logging.progress=true`` against ``false``, paired by seed.

    .venv/bin/python benchmarks/progress_cost.py [--seeds 4100 4101 4102 4103 4104] [--false-first] [--out DIR]

Each seed trains the default config twice, one run at a time, with only ``logging.progress`` different
(``python -m pathrl.train seed=S logging.progress=true|false hydra.run.dir=...``); the pair's order
alternates from seed to seed (true first, then false first; ``--false-first``: the other way round, so
that two rounds run each seed in both orders), so that a drift of the machine's load falls on both
members alike. Both runs of a pair have stdout and stderr on a pseudo-terminal of 120
columns, so that ``true`` draws the tqdm bar (the costly case: a refresh at most every 0.1 s of the
run; off a terminal the run prints one line a periodic evaluation instead). The training seconds are
each run's ``time/elapsed_s`` at its last periodic evaluation (``metrics/scalars/time/elapsed_s.csv``);
the frames and the final coverage of the two members must agree (the bar changes nothing computed).
The 1-minute load average before each run is printed: on a shared machine other processes' work lands
on either member, and the spread of the pairs' differences is the measurement's noise.

Since that noise can be larger than the cost itself, the bar's own work is also timed directly, in this
process: ``Progress.batch`` (what the loop calls after each collector batch) on a pseudo-terminal, each
call drawing the bar (an upper bound: the bar draws at most every 0.1 s), times the run's collector
batches (frames / ``training.frames_per_batch``), over the run's training seconds (``--micro-only``: this
part alone).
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


def bar_cost_per_batch(calls: int = 2000) -> tuple[float, float]:
    """Seconds one ``Progress.batch`` call takes on a pseudo-terminal: drawing the bar each time, and not."""
    from pathrl.schedule import Schedule, Stage, TrainState
    from pathrl.train import Progress

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    stream = os.fdopen(slave, "w", buffering=1)
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    drain = subprocess.Popen(["cat"], stdin=master, **quiet)  # the terminal's reader
    try:
        schedule = Schedule([Stage("explore", 600_000, 4.8, 90.0), Stage("retrain", 400_000, 2.1)], 16384, 100.0)
        out = []
        for interval in (0.0, 3600.0):  # 0: every call draws; 3600: none does (only the postfix is set)
            state = TrainState(best={"coverage": 42.0}, loss={"loss/actor": -1.5, "loss/value": 0.25})
            progress = Progress(True, state, schedule, stream=stream)
            progress.bar.mininterval = interval
            t = time.perf_counter()
            for i in range(calls):
                state.frames = 512 * (i + 1)
                progress.drawn = 0.0 if interval == 0.0 else time.monotonic()
                progress.batch(state, "explore")
            out.append((time.perf_counter() - t) / calls)
            progress.close()
        return out[0], out[1]
    finally:
        stream.close()
        drain.terminate()
        drain.wait()
        os.close(master)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[4100, 4101, 4102, 4103, 4104])
    ap.add_argument("--out", type=Path, default=None, help="where the runs go (default: a temporary directory)")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds a run may take")
    ap.add_argument("--micro-only", action="store_true", help="only the direct timing of the bar's calls")
    ap.add_argument("--false-first", action="store_true", help="the first seed's pair starts with false")
    ap.add_argument("--frames-per-batch", type=int, default=512, help="the default's training.frames_per_batch")
    a = ap.parse_args()
    drawn, undrawn = bar_cost_per_batch()
    print(
        f"Progress.batch on a terminal: {1e6 * drawn:.0f} us a call drawing the bar, {1e6 * undrawn:.0f} us "
        f"a call not drawing it (load {os.getloadavg()[0]:.2f})"
    )
    if a.micro_only:
        return
    out = a.out or Path(tempfile.mkdtemp(prefix="progress_cost_"))
    out.mkdir(parents=True, exist_ok=True)
    print(f"{os.cpu_count()} CPUs; runs in {out}; command: python -m pathrl.train seed=S logging.progress=true|false")
    header = (
        "| seed | order | frames | final coverage % | load (true, false) | bar redraws "
        "| training s, progress=true | training s, false | true - false (s) | (true - false) / false |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    diffs, ratios, bounds = [], [], []
    for i, seed in enumerate(a.seeds):
        order = (True, False) if (i % 2 == 0) != a.false_first else (False, True)
        res = {p: one_run(seed, p, out, a.timeout) for p in order}
        on, off = res[True], res[False]
        if (on["frames"], on["final"]) != (off["frames"], off["final"]):
            sys.exit(f"error: seed {seed}: the two runs differ ({on} against {off}); the bar must change nothing")
        d = on["elapsed"] - off["elapsed"]
        bounds.append(on["frames"] / a.frames_per_batch * drawn / off["elapsed"])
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
    print(
        f"the bar's own work, timed directly: at most {100 * max(bounds):.3f} % of a run's training time "
        f"(every batch drawing the bar; mean {100 * statistics.mean(bounds):.3f} %)"
    )


if __name__ == "__main__":
    main()
