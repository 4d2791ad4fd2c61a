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

    Damage is found and skipped: every chunk is CRC-checked when it is read (all of them at once with
    ``validate_crcs=True``, :meth:`validate`), a damaged one is left out (:attr:`damaged`) and the reading goes
    on with the next; the summary section is checked against the footer's CRC (damaged: the linear pass); a
    damaged record between chunks is passed over to the next chunk whose CRC holds (:meth:`_resync`).

    Attributes:
        channels: topic by channel id.
        metadata: MCAP metadata records by name.
        chunks: the chunk records, in file order (the damaged ones left out once found).
        complete: the file was read to its footer without damage.
        error: what stopped the reading early (a cut), or None.
        damaged: the file offsets of the chunks skipped as damaged.
        notes: damage found outside the chunks (a metadata record, the summary section, bytes passed over).
        counts: the number of messages on each topic the file was written with (the summary's statistics),
            or None (a cut file).
        assumed: the topic of a channel id whose channel record was lost to damage (pathrl's writer registers
            its channels in a fixed order, :data:`pathrl.mcap.schema.WRITER_CHANNELS`), used only once damage
            is found.

    Raises:
        ConfigError: the file starts with the MCAP magic but what follows is not an MCAP record.
    """

    def __init__(self, path: Path, validate_crcs: bool = False, assumed: dict[int, str] | None = None) -> None:
        self.path = path
        self.assumed = dict(assumed or {})  # topics by channel id where damage took the channel records
        self.f = open(path, "rb")
        self.size = os.fstat(self.f.fileno()).st_size
        self.channels: dict[int, str] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.chunks: list[ChunkRef] = []
        self.complete = False
        self.error: str | None = None
        self.damaged: list[int] = []
        self.notes: list[str] = []
        self.counts: dict[str, int] | None = None
        try:
            try:
                self._from_summary()
            except Exception:  # no footer / summary (a cut file), or a damaged summary section
                self.channels, self.metadata, self.chunks, self.counts = {}, {}, [], None
                self._linear()
            if validate_crcs:
                self.validate()
        except BaseException:
            self.f.close()
            raise

    @property
    def damage(self) -> str | None:
        """One phrase for the damage found so far (chunks skipped, other records), or None."""
        parts = []
        if self.damaged:
            n = len(self.damaged)
            at = ", ".join(str(o) for o in self.damaged[:5]) + (", ..." if n > 5 else "")
            parts.append(f"{n} damaged chunk{'s' if n != 1 else ''} skipped (at byte {at})")
        return "; ".join(parts + self.notes) or None

    def validate(self) -> None:
        """CRC-check every chunk now (each is read and decompressed); the damaged ones are left out."""
        good = []
        for ref in self.chunks:
            try:
                self.f.seek(ref.offset)
                chunk_records(self.f.read(ref.length))
            except Exception:
                self._skip(ref)
                continue
            good.append(ref)
        self.chunks = good

    def _skip(self, ref: ChunkRef) -> None:
        if ref.offset not in self.damaged:
            self.damaged.append(ref.offset)
        self.complete = False

    def close(self) -> None:
        self.f.close()

    def _from_summary(self) -> None:
        from mcap.reader import SeekingReader

        reader = SeekingReader(self.f, validate_crcs=True)
        summary = reader.get_summary()
        if summary is None:
            raise ValueError("no summary section")
        self._check_summary_crc()
        self.channels = {cid: ch.topic for cid, ch in summary.channels.items()}
        if summary.statistics is not None:
            self.counts = {}
            for cid, n in summary.statistics.channel_message_counts.items():
                topic = self.channels.get(cid, "")
                self.counts[topic] = self.counts.get(topic, 0) + n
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
        for ix in summary.metadata_indexes:  # each record on its own: a damaged one is named, the others read
            try:
                md = self._record_at(ix.offset, ix.length)
                if md.name != ix.name:
                    raise ValueError(f"named {md.name!r}")
            except Exception:
                self.notes.append(f"the metadata record {ix.name!r} at byte {ix.offset} is damaged")
                continue
            self.metadata[md.name] = dict(md.metadata)
        self.complete = not self.notes

    def _record_at(self, offset: int, length: int):
        """The Metadata record at ``offset`` (``length``: the whole record, as its index says)."""
        from io import BytesIO

        from mcap.data_stream import ReadDataStream
        from mcap.opcode import Opcode
        from mcap.records import Metadata

        self.f.seek(offset)
        raw = self.f.read(length)
        op, n = _HEADER.unpack_from(raw, 0)
        if op != Opcode.METADATA or 9 + n != len(raw):
            raise ValueError("not a metadata record")
        return Metadata.read(ReadDataStream(BytesIO(raw[9:])))

    def _check_summary_crc(self) -> None:
        """The footer's CRC of the summary section (when the writer set one) holds."""
        import zlib

        self.f.seek(self.size - len(MAGIC) - 29)
        footer = self.f.read(29)
        op, _, start, _, crc = struct.unpack("<BQQQI", footer)
        if op != 0x02:
            raise ValueError("no footer")
        if crc:
            self.f.seek(start)
            if zlib.crc32(self.f.read(self.size - len(MAGIC) - 4 - start)) != crc:
                self.notes.append("the summary section is damaged (its CRC does not match; the file was read in order)")
                raise ValueError("summary CRC mismatch")

    def _linear(self) -> None:
        from io import BytesIO

        from mcap.data_stream import ReadDataStream
        from mcap.opcode import Opcode
        from mcap.records import Channel, Metadata

        f, size = self.f, self.size
        f.seek(len(MAGIC))
        last: ChunkRef | None = None
        prev = None  # where the record before this one began (its length may be the damaged one)
        while True:
            pos = f.tell()
            hdr = f.read(9)
            if pos == len(MAGIC) and len(hdr) == 9:  # an MCAP file starts with its header record
                op, length = struct.unpack("<BQ", hdr)
                if op != Opcode.HEADER or length > 1 << 20:
                    from pathrl.errors import ConfigError

                    raise ConfigError(
                        f"{self.path}: not an MCAP log (after the MCAP magic bytes comes no header record, "
                        f"but opcode {op:#04x} of length {length})"
                    )
            bad = len(hdr) == 9 and not (0x01 <= hdr[0] <= 0x0F or hdr[0] >= 0x80)  # an opcode MCAP does not have
            if len(hdr) < 9 or bad or pos + 9 + struct.unpack("<BQ", hdr)[1] > size:
                if last is not None:  # the cut may have taken some of its message indexes
                    last.channels = None
                nxt = self._resync((pos if prev is None else prev) + 1) if len(hdr) == 9 else None
                if nxt is not None:  # a damaged record, not the end: on with the next chunk whose CRC holds
                    self.notes.append(f"a damaged record before byte {pos} (read on from the chunk at byte {nxt})")
                    self.complete = False
                    last, prev = None, None
                    f.seek(nxt)
                    continue
                self.error = (
                    f"the file ends inside a record at byte {pos} of {size}"
                    if hdr
                    else f"the file ends after {size} bytes without a footer"
                )
                return
            op, length = struct.unpack("<BQ", hdr)
            prev = pos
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
                self.complete = not (self.notes or self.damaged)
                return
            if op in (Opcode.METADATA, Opcode.CHANNEL):
                stream = ReadDataStream(BytesIO(f.read(length)))
                try:
                    if op == Opcode.METADATA:
                        md = Metadata.read(stream)
                        self.metadata[md.name] = dict(md.metadata)
                    else:
                        ch = Channel.read(stream)
                        self.channels[ch.id] = ch.topic
                except Exception:  # a damaged record: named, the others read
                    kind = "metadata" if op == Opcode.METADATA else "channel"
                    self.notes.append(f"the {kind} record at byte {pos} is damaged")
            f.seek(pos + 9 + length)

    def _resync(self, start: int, window: int = 1 << 26) -> int | None:
        """The offset of the first whole chunk record at or after ``start`` (within ``window`` bytes) whose
        fields are consistent and whose CRC holds, or None (the file was cut: no whole chunk follows)."""
        self.f.seek(start)
        data = self.f.read(min(window, self.size - start))
        at = data.find(b"\x06")
        while at >= 0:
            if at + 9 + 40 <= len(data):
                (length,) = struct.unpack_from("<Q", data, at + 1)
                if start + at + 9 + length <= self.size and length >= 40:
                    t0, t1, _, _, clen = struct.unpack_from("<QQQII", data, at + 9)
                    kind = data[at + 41 : at + 41 + clen]
                    if t0 <= t1 and clen <= 4 and kind in (b"zstd", b"lz4", b"") and at + 49 + clen <= len(data):
                        (dlen,) = struct.unpack_from("<Q", data, at + 41 + clen)
                        if dlen == length - 40 - clen:
                            self.f.seek(start + at)
                            try:
                                chunk_records(self.f.read(9 + length))
                                return start + at
                            except Exception:
                                pass
            at = data.find(b"\x06", at + 1)
        return None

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
            except Exception:  # a damaged chunk: skipped, on with the next
                self._skip(ref)
                continue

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
                    if topic is None and (self.damaged or self.notes):
                        topic = self.assumed.get(cid)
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
        cids = {
            c for c, t in ({**self.assumed, **self.channels} if self.damage else self.channels).items() if t == topic
        }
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
