"""The grid's /scene messages with their points' text assembled at once (pathrl.mcap.scene.points_texts): the
same bytes as each message formatted alone."""

from __future__ import annotations

import json

import numpy as np

from pathrl.mcap.scene import _HUNDREDTHS, _table_bytes, path_update, path_update_bytes, points_texts
from pathrl.mcap.schema import JSON


def _summary(i: int, path: np.ndarray) -> dict:
    return {
        "episode": i,
        "stage": "grid",
        "start": [float(path[0, 0]), float(path[0, 1])],
        "outcome": "success",
        "steps": len(path) - 1,
        "return": -1.25,
    }


def test_points_texts_give_the_bytes_of_each_message_alone():
    g = np.random.default_rng(3)
    paths = []
    for i in range(400):
        p = g.uniform(-800, 800, (int(g.integers(1, 90)), 2)).astype(np.float32)
        if i % 5 == 0:
            p[0, 0] = -0.001  # rounds to a negative zero: "-0.0"
        if i % 7 == 0:
            p[-1] = (1000.004, -999.996)  # the table's edge
        if i % 9 == 0:
            p[:, 1] = np.round(p[:, 1])  # whole numbers: "12.0"
        paths.append(p)
    paths[10][-1, 1] = 1000.006  # beyond the table: formatted one value at a time
    paths[20][3, 0] = np.nan  # not finite: json.dumps of the whole message
    paths.append(np.array([[1.0, 2.0], [3.5, -4.25]], np.float32))  # short: formatted alone
    texts = points_texts(paths)
    assert texts[10] is None and texts[20] is None and texts[-1] is None  # left to path_update_bytes
    assert texts[0] is not None and texts[0].startswith('{"x":-0.0,"y":')
    assert sum(t is not None for t in texts) == sum(len(p) > 8 for p in paths) - 2
    for i, p in enumerate(paths):
        got = path_update_bytes(5, 7, _summary(i, p), p, 1, table=True, points=texts[i])
        assert got == path_update_bytes(5, 7, _summary(i, p), p, 1, table=True), i
        if i != 20:  # the message json.dumps writes (NaN aside: it writes NaN there too, compared above)
            assert got == json.dumps(path_update(5, 7, _summary(i, p), p, 1), **JSON).encode(), i
        # an eval path (no table): the same text as its points rounded and formatted one at a time
        ev = {**_summary(i, p), "stage": "eval"}
        assert path_update_bytes(5, 7, ev, p, 1, points=texts[i]) == path_update_bytes(5, 7, ev, p, 1), i
    assert points_texts([]) == [] and points_texts([paths[-1]]) == [None]


def test_the_table_is_repr_of_every_hundredth():
    rows, lengths = _table_bytes()
    texts = [r[:n].tobytes().decode() for r, n in zip(rows, lengths)]
    assert texts[:-1] == [repr(k / 100) for k in range(-_HUNDREDTHS, _HUNDREDTHS + 1)] and texts[-1] == "-0.0"
    assert texts[_HUNDREDTHS] == "0.0" and texts[_HUNDREDTHS + 10] == "0.1" and texts[0] == "-1000.0"
    assert not rows[np.arange(len(rows)), np.minimum(lengths, 7)][lengths < 8].any()  # NUL after the text


def test_add_messages_writes_the_bytes_of_add_message():
    # the same messages through mcap's Writer.add_message one at a time and through pathrl's add_messages: the same
    # file, byte for byte (records, chunk boundaries, message indexes, statistics), in chunks of several sizes
    import io

    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    from pathrl.mcap.writer import add_messages

    g = np.random.default_rng(5)
    messages = [
        (int(g.integers(1, 4)), int(t), g.bytes(int(g.integers(0, 3000))))
        for t in np.concatenate((g.integers(10**9, 10**12, 3000), [7, 10**13, 5]))  # times out of order too
    ]

    def write(chunk_size: int, bulk: bool) -> bytes:
        out = io.BytesIO()
        w = Writer(out, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        w.start("pathrl", "test")
        sid = w.register_schema("s", "jsonschema", b"{}")
        for name in ("a", "b", "c"):
            w.register_channel(name, "json", sid)
        if bulk:
            add_messages(w, messages[:1000])
            add_messages(w, iter(messages[1000:]))
        else:
            for ch, t, data in messages:
                w.add_message(ch, t, data, t)
        w.finish()
        return out.getvalue()

    for chunk_size in (1 << 20, 50_000, 1):
        ours, theirs = write(chunk_size, True), write(chunk_size, False)
        assert ours == theirs, chunk_size
    got = [
        (m.channel_id, m.log_time, m.data)
        for _, _, m in make_reader(io.BytesIO(ours)).iter_messages(log_time_order=False)
    ]
    assert got == messages
