"""The independent bag reader of the tests: the `mcap` and `mcap-ros2-support` packages (no rosbags).

MCAP files are read as a stream (no index), so a file a killed writer left is read up to
where it ends; sqlite3 bags are read with Python's sqlite3 and mcap_ros2's CDR decoder.
Messages come back as mcap_ros2's decoded objects, turned into plain dicts and lists.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2._dynamic import generate_dynamic


def plain(obj: Any) -> Any:
    """mcap_ros2's decoded message as dicts and lists of Python scalars."""
    if hasattr(obj, "__slots__") and not isinstance(obj, (str, bytes)):
        return {k: plain(getattr(obj, k)) for k in obj.__slots__}
    if isinstance(obj, (list, tuple)):
        return [plain(x) for x in obj]
    if hasattr(obj, "tolist"):
        return obj.tolist()
    return obj


def _decoder(cache: dict[str, Any], name: str, text: str) -> Any:
    if name not in cache:
        cache[name] = generate_dynamic(name, text)[name]
    return cache[name]


def read_mcap(path: Path) -> tuple[dict[str, list[tuple[int, Any]]], bool]:
    """({topic: [(log time ns, plain message)]}, whether the file was read to its end cleanly)."""
    out: dict[str, list[tuple[int, Any]]] = {}
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[str, Any] = {}

    def handle(rec: Any) -> None:
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
        elif isinstance(rec, Message):
            ch = channels[rec.channel_id]
            sc = schemas[ch.schema_id]
            dec = _decoder(decoders, sc.name, sc.data.decode())
            out.setdefault(ch.topic, []).append((rec.log_time, plain(dec(rec.data))))

    clean = _stream(path, handle, (McapError, EOFError, ValueError, KeyError))
    return out, clean


def read_sqlite(path: Path) -> dict[str, list[tuple[int, Any]]]:
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        defs = {name: text for name, text in conn.execute(
            "SELECT topic_type, encoded_message_definition FROM message_definitions")}
        topics = {tid: (name, typ) for tid, name, typ in conn.execute("SELECT id, name, type FROM topics")}
        decoders: dict[str, Any] = {}
        out: dict[str, list[tuple[int, Any]]] = {}
        for tid, ts, data in conn.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id"):
            name, typ = topics[tid]
            dec = _decoder(decoders, typ, defs[typ])
            out.setdefault(name, []).append((ts, plain(dec(bytes(data)))))
        return out
    finally:
        conn.close()


def read_bag_dir(path: Path) -> dict[str, list[tuple[int, Any]]]:
    """Every file of a bag folder, in split order."""
    out: dict[str, list[tuple[int, Any]]] = {}
    files = sorted(list(path.glob("*.mcap")) + list(path.glob("*.db3")) + list(path.glob("*/*.mcap")),
                   key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    for f in files:
        part = read_mcap(f)[0] if f.suffix == ".mcap" else read_sqlite(f)
        for topic, msgs in part.items():
            out.setdefault(topic, []).extend(msgs)
    return out


def scan_mcap(path: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time ns, serialized data) of every message mcap's stream reader reads from the start of
    the file until it finds what it cannot read (no decoding, no index)."""
    channels: dict[int, str] = {}
    out: list[tuple[str, int, bytes]] = []

    def handle(rec: Any) -> None:
        if isinstance(rec, Channel):
            channels[rec.id] = rec.topic
        elif isinstance(rec, Message) and rec.channel_id in channels:
            out.append((channels[rec.channel_id], rec.log_time, bytes(rec.data)))

    _stream(path, handle, (Exception,))  # whatever stops it, what it read so far is the answer
    return out


def _stream(path: Path, handle: Any, stops: tuple[type[BaseException], ...]) -> bool:
    """Every record of the file, chunks opened, through ``handle``; False if one of ``stops`` ended it."""
    with path.open("rb") as fh:
        try:
            for rec in StreamReader(fh, skip_magic=False, emit_chunks=True).records:
                if isinstance(rec, Chunk):
                    for inner in breakup_chunk(rec):
                        handle(inner)
                else:
                    handle(rec)
        except stops:
            return False
    return True


def sqlite_rows(path: Path, max_id: int) -> list[tuple[str, int, bytes]]:
    """(topic, timestamp ns, data) of every message row sqlite can still read, looked up by id one by one."""
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        conn.execute("PRAGMA writable_schema=ON")  # a file cut short is read only so
        topics = dict(conn.execute("SELECT id, name FROM topics").fetchall())
        out = []
        for i in range(1, max_id + 1):
            try:
                row = conn.execute("SELECT topic_id, timestamp, data FROM messages WHERE id = ?", (i,)).fetchone()
            except sqlite3.DatabaseError:
                continue
            if row is not None and isinstance(row[2], bytes):  # not a row whose data pages are gone
                out.append((topics[row[0]], row[1], row[2]))
        return out
    finally:
        conn.close()
