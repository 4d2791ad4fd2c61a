"""The fast reader under :func:`pathrl.mcap.read_log`: chunks found and decoded by hand (``docs/mcap.md``).

The ``mcap`` library's readers decode every record of every chunk they open. An
inspector's summary needs only the few chunks that hold ``/episode`` messages,
and one episode's steps are a few hundred messages among the thousands that
share its time window. :class:`Scan` therefore:

* lists the chunks from the summary section's chunk indexes (through
  ``mcap.reader.SeekingReader``), or, for a file cut before its footer (a
  writer killed with SIGKILL), by a linear pass over the record headers up to
  the first incomplete record, as a non-seeking reader would;
* opens only the chunks whose channels and time span may hold what is asked for
  (:meth:`Scan.messages`), decompressing and CRC-checking each one itself
  (:func:`chunk_records`), and walks their records with ``struct``;
* finds one episode's ``/step`` messages by searching the chunk bytes for the
  message prefix ``{"episode":<id>,`` (:meth:`Scan.find`) instead of decoding
  every record.

Record layouts are those of the MCAP specification (https://mcap.dev/spec).
``tests/test_mcap.py`` checks that :meth:`Scan.messages` yields exactly what
``mcap.reader.make_reader(...).iter_messages()`` does.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

__all__ = ["MAGIC", "ChunkRef", "Scan", "chunk_records"]

MAGIC = b"\x89MCAP0\r\n"

_HEADER = struct.Struct("<BQ")  # opcode, record length
_MESSAGE = struct.Struct("<HIQ")  # channel id, sequence, log time (then publish time, data)
_MESSAGE_HEAD = 2 + 4 + 8 + 8
_CHANNEL = struct.Struct("<HHI")  # id, schema id, topic length
_OP_MESSAGE, _OP_CHANNEL, _OP_CHUNK = 0x05, 0x04, 0x06


@dataclass
class ChunkRef:
    """Where one chunk record lies in the file and what it may hold."""

    offset: int  # file offset of the chunk record (its opcode byte)
    length: int  # length of the whole record, header included
    start: int  # first and last log time of its messages, ns
    end: int
    channels: set[int] | None  # channel ids with messages in it; None: unknown


class Scan:
    """The chunks and metadata of one log file: from its summary section, else by a linear pass.

    A finished file is read through its summary section (chunk indexes say which
    channels and times each chunk holds, so unneeded chunks are never read). A file
    without one (a writer killed before ``finish()``) is scanned record by record up
    to the first incomplete record, as a non-seeking reader would.

    Attributes:
        channels: topic by channel id.
        metadata: MCAP metadata records by name.
        chunks: the chunk records, in file order.
        complete: the file was read to its footer without damage.
        error: what stopped the reading early (a cut, a damaged chunk), or None.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.f = open(path, "rb")
        self.size = os.fstat(self.f.fileno()).st_size
        self.channels: dict[int, str] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.chunks: list[ChunkRef] = []
        self.complete = False
        self.error: str | None = None
        try:
            self._from_summary()
        except Exception:  # no footer / summary: a cut file
            self.channels, self.metadata, self.chunks = {}, {}, []
            self._linear()

    def close(self) -> None:
        self.f.close()

    def _from_summary(self) -> None:
        from mcap.reader import SeekingReader

        reader = SeekingReader(self.f)
        summary = reader.get_summary()
        if summary is None:
            raise ValueError("no summary section")
        self.channels = {cid: ch.topic for cid, ch in summary.channels.items()}
        for ix in summary.chunk_indexes:
            self.chunks.append(
                ChunkRef(
                    ix.chunk_start_offset,
                    ix.chunk_length,
                    ix.message_start_time,
                    ix.message_end_time,
                    set(ix.message_index_offsets),
                )
            )
        for md in reader.iter_metadata():
            self.metadata[md.name] = dict(md.metadata)
        self.complete = True

    def _linear(self) -> None:
        from io import BytesIO

        from mcap.data_stream import ReadDataStream
        from mcap.opcode import Opcode
        from mcap.records import Channel, Metadata

        f, size = self.f, self.size
        f.seek(len(MAGIC))
        last: ChunkRef | None = None
        while True:
            pos = f.tell()
            hdr = f.read(9)
            if len(hdr) < 9 or pos + 9 + struct.unpack("<BQ", hdr)[1] > size:
                self.error = (
                    f"the file ends inside a record at byte {pos} of {size}"
                    if hdr
                    else f"the file ends after {size} bytes without a footer"
                )
                if last is not None:  # the cut may have taken some of its message indexes
                    last.channels = None
                return
            op, length = struct.unpack("<BQ", hdr)
            if op == Opcode.CHUNK:
                start, end = struct.unpack("<QQ", f.read(16))
                last = ChunkRef(pos, 9 + length, start, end, set())
                self.chunks.append(last)
                f.seek(pos + 9 + length)
                continue
            if op == Opcode.MESSAGE_INDEX and last is not None:
                (cid,) = struct.unpack("<H", f.read(2))
                last.channels.add(cid)
                f.seek(pos + 9 + length)
                continue
            last = None
            if op == Opcode.FOOTER:
                self.complete = True
                return
            if op in (Opcode.METADATA, Opcode.CHANNEL):
                stream = ReadDataStream(BytesIO(f.read(length)))
                if op == Opcode.METADATA:
                    md = Metadata.read(stream)
                    self.metadata[md.name] = dict(md.metadata)
                else:
                    ch = Channel.read(stream)
                    self.channels[ch.id] = ch.topic
            f.seek(pos + 9 + length)

    def _chunks(self, topics: set[str], windows: list[tuple[int, int]] | None) -> Iterator[bytes]:
        """The decompressed records of each chunk that may hold messages on ``topics`` within ``windows``."""
        for ref in self.chunks:
            # without message indexes (or with some cut off) a chunk may hold anything: decode it
            known = bool(ref.channels) and ref.channels <= set(self.channels)
            if known:
                if not {self.channels[c] for c in ref.channels} & topics:
                    continue
                if windows is not None and not any(a <= ref.end and ref.start <= b for a, b in windows):
                    continue
            try:
                self.f.seek(ref.offset)
                raw = self.f.read(ref.length)
                yield chunk_records(raw)
            except Exception as err:  # a damaged chunk: keep what came before it
                self.error = f"the chunk at byte {ref.offset} is damaged ({type(err).__name__}: {err})"
                self.complete = False
                return

    def messages(
        self, topics: set[str], windows: list[tuple[int, int]] | None = None
    ) -> Iterator[tuple[str, int, bytes]]:
        """``(topic, log_time, data)`` of the wanted topics, in file order, reading only chunks that may hold them.

        ``windows``: ``[(start, end), ...]`` log-time intervals (ns, inclusive); chunks that
        overlap none of them are skipped (the messages of a chunk that is read are all yielded).
        """
        for data in self._chunks(topics, windows):
            pos, n = 0, len(data)
            while pos + 9 <= n:
                op, length = _HEADER.unpack_from(data, pos)
                body, pos = pos + 9, pos + 9 + length
                if op == _OP_MESSAGE:
                    cid, _, log_time = _MESSAGE.unpack_from(data, body)
                    topic = self.channels.get(cid)
                    if topic in topics:
                        yield topic, log_time, data[body + _MESSAGE_HEAD : pos]
                elif op == _OP_CHANNEL:
                    cid, _, tlen = _CHANNEL.unpack_from(data, body)
                    self.channels[cid] = data[body + 8 : body + 8 + tlen].decode()

    def find(
        self, topic: str, prefixes: dict[bytes, int], windows: list[tuple[int, int]]
    ) -> Iterator[tuple[int, bytes]]:
        """``(key, data)`` of the messages on ``topic`` whose data starts with one of ``prefixes``.

        Searches each chunk's bytes for the prefixes (C speed) instead of walking its
        records: how one episode's steps are found among thousands that share a time window.
        """
        cids = {c for c, t in self.channels.items() if t == topic}
        for data in self._chunks({topic}, windows):
            for prefix, key in prefixes.items():
                at = data.find(prefix)
                while at >= 0:
                    rec = at - 9 - _MESSAGE_HEAD
                    if rec >= 0 and data[rec] == _OP_MESSAGE:
                        (length,) = struct.unpack_from("<Q", data, rec + 1)
                        (cid,) = struct.unpack_from("<H", data, rec + 9)
                        if cid in cids:
                            yield key, data[at : rec + 9 + length]
                    at = data.find(prefix, at + 1)


def chunk_records(raw: bytes) -> bytes:
    """The records inside one chunk record (opcode and length included), decompressed and CRC-checked."""
    import zlib

    op, length = _HEADER.unpack_from(raw, 0)
    if op != _OP_CHUNK or len(raw) != 9 + length:
        raise ValueError("not a whole chunk record")
    _, _, usize, crc, clen = struct.unpack_from("<QQQII", raw, 9)
    compression = raw[9 + 32 : 9 + 32 + clen].decode()
    at = 9 + 32 + clen
    (dlen,) = struct.unpack_from("<Q", raw, at)
    body = raw[at + 8 : at + 8 + dlen]
    if len(body) != dlen:
        raise ValueError("chunk data cut short")
    if compression == "zstd":
        import zstandard

        data = zstandard.ZstdDecompressor().decompress(body, max_output_size=usize)
    elif compression == "lz4":
        import lz4.frame

        data = lz4.frame.decompress(body)
    elif compression == "":
        data = body
    else:
        raise ValueError(f"unsupported chunk compression {compression!r}")
    if len(data) != usize or (crc and zlib.crc32(data) != crc):
        raise ValueError("chunk CRC mismatch")
    return data
