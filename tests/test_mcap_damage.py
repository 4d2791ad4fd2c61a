"""Damage in an MCAP log is found, reported and skipped (pathrl/mcap/_fastscan.py, reader.py, pathrl.inspect).

A log of 16 flushed rollouts (a chunk of paths and steps, then a chunk of ``/episode`` summaries, each) is
damaged on purpose. Which episodes a damaged chunk held is found independently of pathrl's reader: the
``mcap`` library's own ``Chunk.read`` and ``breakup_chunk`` on the intact file, chunk by chunk (the
summary's chunk indexes).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from pathrl.errors import ConfigError
from pathrl.mcap import EpisodeLogger, read_log

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    from pathrl.env import make_env

    torch.manual_seed(0)
    env = make_env("single", "apf_delta", num_envs=8, seed=0, reward_terms=True, max_steps=60)
    path = tmp_path_factory.mktemp("log")
    logger = EpisodeLogger.from_env(path, env, train_every=1)
    for _ in range(16):
        logger.log_rollout(env.rollout(60, break_when_any_done=False), "eval")
    logger.close()
    return path / "episodes.mcap"


def chunk_episodes(path: Path) -> list[tuple[int, int, list[int]]]:
    """``(offset, length, episode ids)`` of every chunk, by the mcap library alone."""
    from mcap.data_stream import ReadDataStream
    from mcap.reader import SeekingReader, breakup_chunk
    from mcap.records import Chunk, Message

    out = []
    with open(path, "rb") as f:
        summary = SeekingReader(f).get_summary()
        topics = {cid: ch.topic for cid, ch in summary.channels.items()}
        for ix in summary.chunk_indexes:
            f.seek(ix.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(f))
            ids = [
                json.loads(r.data)["episode"]
                for r in breakup_chunk(chunk, validate_crc=True)
                if isinstance(r, Message) and topics[r.channel_id] == "/episode"
            ]
            out.append((ix.chunk_start_offset, ix.chunk_length, ids))
    return out


def inspect(path: Path, *args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PATHRL_TRACEBACK"}
    return subprocess.run(
        [sys.executable, "-m", "pathrl.inspect", str(path), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=120,
    )


def test_the_log_has_several_chunks_of_summaries(log):
    chunks = chunk_episodes(log)
    with_eps = [c for c in chunks if c[2]]
    assert len(with_eps) >= 8
    assert sorted(i for c in chunks for i in c[2]) == [ep["episode"] for ep in read_log(log).episodes]


def test_one_flipped_byte_inside_a_chunk_is_reported_and_skipped(log, tmp_path):
    intact = read_log(log)
    offset, length, lost = chunk_episodes(log)[2 * 3 + 1]  # the fourth rollout's summaries
    assert lost
    raw = bytearray(log.read_bytes())
    raw[offset + length - 20] ^= 0x10  # inside the chunk's compressed records
    bad = tmp_path / "episodes.mcap"
    bad.write_bytes(raw)

    data = read_log(bad)
    assert data.damaged and data.lost == len(lost) and data.parts[0].lost == len(lost)
    assert data.episodes == [ep for ep in intact.episodes if ep["episode"] not in lost]
    assert f"1 damaged chunk skipped (at byte {offset})" in data.notice and str(bad) in data.notice

    out = inspect(bad)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 0 and len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert lines[0].startswith(f"warning: recovered {len(data.episodes)} episodes from a damaged file {bad}:")
    assert f"{len(lost)} episodes lost" in lines[0]
    got = json.loads(inspect(bad, "json=true").stdout)
    assert got["damaged"] is True and got["lost"] == len(lost) and got["all"]["episodes"] == len(data.episodes)
    # the same file without the check of every chunk: the summary pass meets the damaged chunk and skips it too
    assert read_log(bad, steps=False, validate_crcs=False).episodes == data.episodes


def test_a_flipped_byte_in_a_chunk_of_steps_is_found_though_the_summary_never_reads_it(log, tmp_path):
    chunks = chunk_episodes(log)
    offset, length, ids = chunks[4]  # the third rollout's paths and steps
    assert not ids
    raw = bytearray(log.read_bytes())
    raw[offset + length // 2] ^= 0x01
    bad = tmp_path / "steps.mcap"
    bad.write_bytes(raw)
    data = read_log(bad, steps=False)
    assert data.damaged and data.lost == 0 and len(data.episodes) == len(read_log(log, steps=False).episodes)
    assert f"at byte {offset}" in data.notice
    assert not read_log(bad, steps=False, validate_crcs=False).damaged  # unseen without the check


def damaged_front(log: Path, fraction: float) -> tuple[bytearray, int]:
    """Every 997th byte flipped over the first ``fraction`` of the file; the end of the damage."""
    raw = bytearray(log.read_bytes())
    end = int(len(raw) * fraction)
    for i in range(997, end, 997):
        raw[i] ^= 0xFF
    return raw, end


def test_a_log_damaged_in_its_first_part_keeps_the_intact_chunks(log, tmp_path):
    raw, end = damaged_front(log, 0.5)
    bad = tmp_path / "front.mcap"
    bad.write_bytes(raw)
    intact = {ep["episode"]: ep for ep in read_log(log).episodes}
    after = [i for offset, _, ids in chunk_episodes(log) if offset > end for i in ids]
    assert len(after) >= 20
    data = read_log(bad)
    got = [ep["episode"] for ep in data.episodes]
    assert set(after) <= set(got)  # every episode of an intact chunk after the damage
    assert all(ep == intact[ep["episode"]] for ep in data.episodes)  # nothing invented or altered
    assert data.damaged and data.lost == len(intact) - len(got) > 0
    out = inspect(bad)
    assert out.returncode == 0 and out.stderr.startswith("warning: ") and len(out.stderr.splitlines()) == 1


@pytest.mark.parametrize("cut", [0.6, 0.75, 0.9, 0.97])
def test_a_damaged_and_cut_log_keeps_the_intact_chunks_before_the_cut(log, tmp_path, cut):
    """No summary section: the file is read in order, a damaged record is passed over to the next chunk whose
    CRC holds."""
    raw, end = damaged_front(log, 0.4)
    chunks = chunk_episodes(log)
    offset = next(o for o, _, ids in chunks if o > end and ids)  # the first intact chunk of summaries after it
    raw[offset + 2] ^= 0x01  # its record length: the pass in order lands amid the next record
    size = int(len(raw) * cut)
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(raw[:size])
    intact = {ep["episode"]: ep for ep in read_log(log).episodes}
    between = [i for o, length, ids in chunks if o > offset and o + length <= size for i in ids]
    assert between or cut < 0.7
    data = read_log(bad)
    got = [ep["episode"] for ep in data.episodes]
    assert set(between) <= set(got) and all(ep == intact[ep["episode"]] for ep in data.episodes)
    assert data.damaged and data.recovered and "it ends early" in data.notice
    assert "a damaged record before byte" in data.notice


def test_the_mcap_magic_followed_by_garbage_is_an_error(log, tmp_path):
    bad = tmp_path / "garbage.mcap"
    bad.write_bytes(log.read_bytes()[:8] + bytes((i * 37 + 11) % 256 for i in range(20_000)))
    with pytest.raises(ConfigError, match="not an MCAP log"):
        read_log(bad)
    out = inspect(bad)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert lines[0].startswith(f"error: {bad}: not an MCAP log")


FULL_DISK = """
import resource, signal, sys, torch
torch.set_num_threads(1)
from pathrl.env import make_env
from pathrl.errors import RunFault
from pathrl.mcap import EpisodeLogger
env = make_env("single", "apf_delta", num_envs=8, seed=0, reward_terms=True, max_steps=60)
log = EpisodeLogger.from_env(sys.argv[1], env, train_every=1)
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG, as on a full disk
resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, resource.RLIM_INFINITY))
try:
    for _ in range(8):
        log.log_rollout(env.rollout(60, break_when_any_done=False), "eval")
except RunFault as err:  # log_rollout names the file it cannot write
    print(f"error: {err}", file=sys.stderr)
    if sys.argv[2] == "close":
        try:
            log.close()
        except RunFault as fault:
            print(f"close: {fault}", file=sys.stderr)
    sys.exit(1)
"""


@pytest.mark.parametrize("how", ["at-exit", "close"])
def test_a_full_disk_ends_in_one_line_without_a_traceback_at_exit(tmp_path, how):
    """The log's writes fail; the process reports it in one line and exits: the logger's close at interpreter
    exit says nothing more (an explicit close names the file), and the log reads as a cut one."""
    out = subprocess.run(
        [sys.executable, "-c", FULL_DISK, str(tmp_path), how], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 1 and lines[0] == f"error: {tmp_path / 'episodes.mcap'}: cannot write it (File too large)"
    if how == "close":
        assert lines[1:] == [f"close: {tmp_path / 'episodes.mcap'}: cannot write it (File too large)"]
    else:
        assert lines[1:] == []
    data = read_log(tmp_path)
    # how many eval episodes reached the disk before the limit depends on the logger's time window
    # (EpisodeLogger.log_rollout), so only the file's state is checked: a cut log, nothing damaged
    assert data.recovered and not data.damaged
