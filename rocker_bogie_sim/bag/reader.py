"""A tolerant reader of rosbag2 bags, MCAP or sqlite3, that reads what it can.

MCAP files are scanned record by record (no index needed), so a file cut short by a
SIGKILL or a full disk reads up to its last whole chunk; sqlite3 files are read with
Python's sqlite3. The types come from the bag's own message definitions (MCAP schemas, the
sqlite3 ``message_definitions`` table), else from the typestore of :mod:`.types`.
What could not be read is in :attr:`ReadReport.problems`, with how much was read.
"""

from __future__ import annotations

import mmap
import re
import shutil
import sqlite3
import struct
import tempfile
from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..errors import RockerBogieError
from .types import default_typestore

MCAP_MAGIC = b"\x89MCAP0\r\n"
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


class BagReadError(RockerBogieError):
    """Nothing could be read from the bag (not a bag, or unreadable from its first byte)."""


@dataclass
class ReadReport:
    """How much of a bag was read."""

    files: list[Path] = field(default_factory=list)
    bytes_total: int = 0
    bytes_read: int = 0
    messages: int = 0
    undecodable: int = 0
    problems: list[str] = field(default_factory=list)
    has_metadata: bool = False

    @property
    def complete(self) -> bool:
        return not self.problems

    def describe(self) -> str:
        pct = 100.0 * self.bytes_read / self.bytes_total if self.bytes_total else 100.0
        return (f"read {self.messages} messages, {self.bytes_read} of {self.bytes_total} bytes ({pct:.1f} %) "
                f"of {len(self.files)} file(s)")


@dataclass
class RawMessage:
    topic: str
    msgtype: str
    timestamp: int  # ns, the bag's log time
    data: bytes


def _split_index(p: Path) -> tuple[int, str]:
    m = re.search(r"_(\d+)\.(mcap|db3)$", p.name)
    return (int(m.group(1)) if m else 0, p.name)


def bag_files(path: str | Path) -> tuple[list[Path], bool]:
    """The storage files of a bag folder (or a single file) in order, and whether metadata.yaml is there."""
    p = Path(path)
    if p.is_file():
        if p.suffix not in (".mcap", ".db3"):
            raise BagReadError(f"{p}: not a bag file (expected .mcap or .db3)")
        return [p], False
    if not p.is_dir():
        raise BagReadError(f"{p}: no such bag file or folder")
    meta = p / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            names = list(info.get("relative_file_paths") or [])
        except Exception:  # a broken metadata.yaml: fall back to the files themselves
            names = []
        files = [p / n for n in names if (p / n).is_file()]
        if files and len(files) == len(names):
            return files, True
    found = [f for pattern in ("*.mcap", "*.db3", "*/*.mcap", "*/*.db3") for f in p.glob(pattern)]
    if not found:
        raise BagReadError(f"{p}: no .mcap or .db3 files in this folder (is it a bag?)")
    return sorted(found, key=_split_index), False


class _Types:
    """Message classes from the bag's own definitions, else from the default typestore."""

    def __init__(self) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.store = get_typestore(Stores.EMPTY)
        self._fallback: Any = None
        self.notes: list[str] = []

    def add_definition(self, msgtype: str, encoding: str, text: str) -> None:
        from rosbags.typesys import get_types_from_idl, get_types_from_msg

        if msgtype in self.store.fielddefs or not text.strip():
            return
        try:
            types = get_types_from_msg(text, msgtype) if encoding == "ros2msg" else get_types_from_idl(text)
            self.store.register({k: v for k, v in types.items() if k not in self.store.fielddefs})
        except Exception as exc:  # a definition rosbags cannot parse: the typestore's, if any, is used
            self.notes.append(f"definition of {msgtype} in the bag cannot be parsed ({exc})")

    def ensure(self, msgtype: str) -> bool:
        if msgtype in self.store.fielddefs:
            return True
        if self._fallback is None:
            self._fallback = default_typestore()
        fb = self._fallback
        if msgtype not in fb.fielddefs:
            return False
        todo, seen = [msgtype], set()
        while todo:
            t = todo.pop()
            if t in seen or t in self.store.fielddefs:
                continue
            seen.add(t)
            _, fields = fb.fielddefs[t]
            for _, desc in fields:
                todo.extend(_names(desc))
        self.store.register({t: fb.fielddefs[t] for t in seen if t not in self.store.fielddefs})
        return True

    def deserialize(self, data: bytes, msgtype: str) -> Any:
        return self.store.deserialize_cdr(data, msgtype)


def _names(desc: Any) -> list[str]:
    from rosbags.interfaces import Nodetype

    kind, rest = desc
    if kind == Nodetype.NAME:
        return [rest]
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _names(rest[0])
    return []


# ---------------------------------------------------------------------- MCAP
def _string(buf: Any, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    return bytes(buf[pos + 4:pos + 4 + n]).decode(), pos + 4 + n


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        try:
            from compression import zstd  # type: ignore[import-not-found]
        except ImportError:
            from backports import zstd
        return bytes(zstd.decompress(data))
    if compression == "lz4":
        from lz4.frame import decompress  # type: ignore[import-untyped]

        return bytes(decompress(data))
    raise ValueError(f"unsupported chunk compression '{compression}'")


class _McapScan:
    def __init__(self, path: Path, types: _Types, report: ReadReport) -> None:
        self.path = path
        self.types = types
        self.report = report
        self.schemas: dict[int, tuple[str, str, str]] = {}
        self.channels: dict[int, tuple[str, str]] = {}
        self.pos = 0  # top-level read position; -1 once the data-end record was reached
        self.inner_pos = 0  # read position inside the chunk being read

    def _records(self, buf: Any, start: int, end: int, top: bool, base: int) -> Iterator[RawMessage]:
        pos = start
        while pos < end:
            if pos + 9 > end:
                raise _Truncated(base + pos, f"a record header at byte {base + pos} is cut off")
            op = buf[pos]
            (length,) = _U64.unpack_from(buf, pos + 1)
            body = pos + 9
            if body + length > end:
                whole = base + pos
                if top and op == 0x06:
                    whole = yield from self._partial_chunk(buf, body, end)
                raise _Truncated(whole, f"the record at byte {base + pos} (opcode 0x{op:02x}) claims "
                                        f"{length} bytes but only {end - body} follow")
            if op == 0x03:  # schema
                (sid,) = _U16.unpack_from(buf, body)
                name, q = _string(buf, body + 2)
                enc, q = _string(buf, q)
                (n,) = _U32.unpack_from(buf, q)
                text = bytes(buf[q + 4:q + 4 + n]).decode()
                self.schemas[sid] = (name, enc, text)
                self.types.add_definition(name, enc, text)
            elif op == 0x04:  # channel
                cid, sid = struct.unpack_from("<HH", buf, body)
                topic, q = _string(buf, body + 4)
                self.channels[cid] = (topic, self.schemas.get(sid, ("", "", ""))[0])
            elif op == 0x05:  # message
                (cid,) = _U16.unpack_from(buf, body)
                (log_time,) = _U64.unpack_from(buf, body + 6)
                topic, msgtype = self.channels.get(cid, ("", ""))
                if topic:
                    yield RawMessage(topic, msgtype, log_time, bytes(buf[body + 22:body + length]))
            elif op == 0x06 and top:  # chunk
                (usize,) = _U64.unpack_from(buf, body + 16)
                comp, q = _string(buf, body + 28)
                (csize,) = _U64.unpack_from(buf, q)
                try:
                    inner = _decompress(bytes(buf[q + 8:q + 8 + csize]), comp, usize)
                except Exception as exc:
                    raise _Truncated(base + pos, f"the chunk at byte {base + pos} cannot be decompressed "
                                                 f"({exc})") from exc
                yield from self._records(inner, 0, len(inner), False, base + pos)
            elif op == 0x0F and top:  # data end: the summary follows
                self.pos = -1
                return
            pos = body + length
            if top:
                self.pos = pos
            else:
                self.inner_pos = pos
        if top and pos >= end:
            raise _Truncated(base + pos, "the file ends without its data-end record (the writer did not close it)")

    def _partial_chunk(self, buf: Any, body: int, end: int) -> Generator[RawMessage, None, int]:
        """The whole records of a cut-off uncompressed chunk (a compressed one cannot be read in part);
        returns the file offset up to which records were whole."""
        start = body - 9
        try:
            comp, q = _string(buf, body + 28)
        except (struct.error, UnicodeDecodeError):
            return start
        if comp != "":
            return start
        data = bytes(buf[q + 8:end])
        self.inner_pos = 0
        try:
            yield from self._records(data, 0, len(data), False, 0)
        except _Truncated:
            pass
        return q + 8 + self.inner_pos

    def messages(self) -> Iterator[RawMessage]:
        size = self.path.stat().st_size
        if size < len(MCAP_MAGIC):
            self.report.problems.append(f"{self.path.name}: {size} bytes, too short to be MCAP")
            return
        with self.path.open("rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            if buf[:8] != MCAP_MAGIC:
                self.report.problems.append(f"{self.path.name}: not an MCAP file (bad magic bytes)")
                return
            self.pos = 8
            try:
                yield from self._records(buf, 8, size, True, 0)
            except _Truncated as exc:
                self.pos = max(self.pos, exc.offset)
                self.report.problems.append(f"{self.path.name}: stopped at byte {exc.offset} of {size}: {exc.why}")
            except (struct.error, UnicodeDecodeError, IndexError) as exc:
                self.report.problems.append(f"{self.path.name}: corrupt record after byte {self.pos} ({exc}); "
                                            "stopped reading there")
            finally:
                self.report.bytes_read += size if self.pos < 0 else self.pos


class _Truncated(Exception):
    def __init__(self, offset: int, why: str) -> None:
        super().__init__(why)
        self.offset = offset
        self.why = why


# ---------------------------------------------------------------------- sqlite3
def _sqlite_messages(path: Path, types: _Types, report: ReadReport) -> Iterator[RawMessage]:
    tmp: tempfile.TemporaryDirectory[str] | None = None
    src = path
    journal = path.with_name(path.name + "-journal")
    if journal.exists():  # a killed writer: roll back on a copy, never touch the input
        tmp = tempfile.TemporaryDirectory()
        src = Path(tmp.name) / path.name
        shutil.copy2(path, src)
        shutil.copy2(journal, Path(tmp.name) / journal.name)
    size = path.stat().st_size
    try:
        conn = sqlite3.connect(f"file:{src}?mode={'rw' if tmp else 'ro'}", uri=True)
        try:
            tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            if "message_definitions" in tables:
                for name, enc, text in conn.execute(
                        "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"):
                    types.add_definition(name, enc, text)
            topics = {tid: (name, typ) for tid, name, typ in conn.execute("SELECT id, name, type FROM topics")}
            done = 0
            for tid, ts, data in conn.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id"):
                topic, typ = topics.get(tid, ("", ""))
                done += len(data)
                if topic:
                    yield RawMessage(topic, typ, ts, bytes(data))
            report.bytes_read += size
        except sqlite3.DatabaseError as exc:
            report.problems.append(f"{path.name}: sqlite3 error after the messages read so far: {exc}")
        finally:
            conn.close()
    except sqlite3.DatabaseError as exc:
        report.problems.append(f"{path.name}: cannot open as sqlite3: {exc}")
    finally:
        if tmp is not None:
            tmp.cleanup()


# ---------------------------------------------------------------------- API
class BagSource:
    """The messages of a bag, decoded lazily, in the order they were written."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.files, has_meta = bag_files(self.path)
        self.report = ReadReport(files=self.files, bytes_total=sum(f.stat().st_size for f in self.files),
                                 has_metadata=has_meta)
        if not has_meta and self.path.is_dir():
            self.report.problems.append("no metadata.yaml (the recorder did not close the bag): files were scanned")
        self.types = _Types()

    def raw(self) -> Iterator[RawMessage]:
        for f in self.files:
            if f.suffix == ".db3":
                yield from _sqlite_messages(f, self.types, self.report)
            else:
                yield from _McapScan(f, self.types, self.report).messages()

    def messages(self, topics: set[str] | None = None,
                 progress: Callable[[int, int], None] | None = None) -> Iterator[tuple[str, str, int, Any]]:
        """(topic, msgtype, timestamp ns, rosbags message) for every decodable message."""
        bad_types: set[str] = set()
        n = 0
        for m in self.raw():
            self.report.messages += 1
            n += 1
            if progress is not None and n % 2000 == 0:
                progress(self.report.bytes_read, self.report.bytes_total)
            if topics is not None and m.topic not in topics:
                continue
            if m.msgtype in bad_types or not self.types.ensure(m.msgtype):
                if m.msgtype not in bad_types:
                    self.report.problems.append(f"{m.topic}: type {m.msgtype} has no definition: skipped")
                bad_types.add(m.msgtype)
                self.report.undecodable += 1
                continue
            try:
                msg = self.types.deserialize(m.data, m.msgtype)
            except Exception as exc:
                self.report.undecodable += 1
                if self.report.undecodable <= 3:
                    self.report.problems.append(f"{m.topic}: a message at {m.timestamp} ns cannot be decoded ({exc})")
                continue
            yield m.topic, m.msgtype, m.timestamp, msg
        if progress is not None:
            progress(self.report.bytes_read, self.report.bytes_total)
        self.report.problems.extend(self.types.notes)


def read_bag(path: str | Path, topics: set[str] | None = None,
             progress: Callable[[int, int], None] | None = None) -> tuple[dict[str, list[tuple[int, Any]]],
                                                                          dict[str, str], ReadReport]:
    """All decodable messages by topic: ({topic: [(timestamp ns, msg)]}, {topic: type}, report).

    Raises :class:`BagReadError` when not one message could be read and the bag is broken.
    """
    src = BagSource(path)
    out: dict[str, list[tuple[int, Any]]] = {}
    types: dict[str, str] = {}
    for topic, msgtype, ts, msg in src.messages(topics, progress):
        out.setdefault(topic, []).append((ts, msg))
        types[topic] = msgtype
    rep = src.report
    if not out and rep.problems and rep.messages == 0:
        raise BagReadError(f"{path}: no message could be read: {'; '.join(rep.problems)}")
    return out, types, rep


def reindex(path: str | Path) -> dict[str, Any]:
    """Make a bag whose writer was killed whole again: every readable message is rewritten into
    complete files (MCAP summary and index, or a closed sqlite3 database) and metadata.yaml is
    written. The messages, their order and their timestamps are kept; the cut-off tail is gone.
    """
    from .writer import BagWriter

    p = Path(path)
    src = BagSource(p)
    tmp = p.parent / f".{p.name}.reindex"
    if tmp.exists():
        shutil.rmtree(tmp)
    storage = "sqlite3" if src.files[0].suffix == ".db3" else "mcap"
    out = BagWriter(tmp, storage=storage, store=src.types.store, flush_interval_s=None)
    n_files = 0
    for f in src.files:
        n_files += 1
        if n_files > 1:
            out.split_now()
        it = _sqlite_messages(f, src.types, src.report) if f.suffix == ".db3" else \
            _McapScan(f, src.types, src.report).messages()
        for m in it:
            if not src.types.ensure(m.msgtype):
                continue
            out.add_topic(m.topic, m.msgtype)
            out.write_raw(m.topic, m.timestamp, m.data)
    meta = out.close()
    for f in src.files:
        f.unlink()
        if f.parent != p and not any(f.parent.iterdir()):
            f.parent.rmdir()
    for old in (p / "metadata.yaml", *p.glob("*-journal")):
        old.unlink(missing_ok=True)
    for new in tmp.iterdir():
        new.replace(p / new.name.replace(tmp.name, p.name, 1))
    tmp.rmdir()
    info = meta["rosbag2_bagfile_information"]
    info["relative_file_paths"] = [n.replace(tmp.name, p.name, 1) for n in info["relative_file_paths"]]
    for e in info["files"]:
        e["path"] = e["path"].replace(tmp.name, p.name, 1)
    (p / "metadata.yaml").write_text(yaml.safe_dump(meta, default_flow_style=False, sort_keys=False))
    return meta
