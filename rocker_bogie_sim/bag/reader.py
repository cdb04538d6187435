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
from collections.abc import Callable, Iterator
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


def storage_files(folder: Path) -> list[Path]:
    """Every storage file of a bag folder, in split order: ``NAME_<i>.mcap|db3`` and the file a writer
    was writing when it was killed (``NAME_<i>/NAME_<i>.mcap|db3``, in a sub-folder of its own with no
    metadata.yaml; a sub-folder holding a bag of its own is not part of this bag)."""
    found = [f for pattern in ("*.mcap", "*.db3") for f in folder.glob(pattern) if f.is_file()]
    for sub in folder.iterdir():
        if sub.is_dir() and not (sub / "metadata.yaml").exists():
            found += [f for f in (sub / f"{sub.name}.mcap", sub / f"{sub.name}.db3") if f.is_file()]
    return sorted(found, key=_split_index)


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
    found = storage_files(p)
    if not found:
        raise BagReadError(f"{p}: no .mcap or .db3 files in this folder (is it a bag?)")
    return found, False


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


_OPS = {0x01: "header", 0x02: "footer", 0x03: "schema", 0x04: "channel", 0x05: "message", 0x06: "chunk",
        0x07: "message index", 0x08: "chunk index", 0x09: "attachment", 0x0A: "attachment index",
        0x0B: "statistics", 0x0C: "metadata", 0x0D: "metadata index", 0x0E: "summary offset", 0x0F: "data end"}
_RESYNC = re.compile(rb"[\x03\x04\x05\x06\x07\x08\x0c\x0f]")  # records that start again after damage
_COMPRESSIONS = ("", "zstd", "lz4")
_CHUNK_HEAD = 8 + 8 + 8 + 4  # start time, end time, uncompressed size, CRC; then compression, size, data


class _Bad(Exception):
    """A record that does not parse."""


def _str_end(buf: Any, pos: int, end: int) -> int:
    """Where the length-prefixed string at ``pos`` ends (or :class:`_Bad`)."""
    if pos + 4 > end:
        raise _Bad("a string runs past its record")
    (n,) = _U32.unpack_from(buf, pos)
    if pos + 4 + n > end:
        raise _Bad("a string runs past its record")
    return pos + 4 + n


class _McapScan:
    """Every record of an MCAP file that can be read, by scanning (no index needed).

    Damaged bytes (a flipped length, a cut-off chunk, garbage) do not end the scan: it searches
    on for the next place where whole records start again (a record and the one after it parse)
    and reads on from there; each skipped range is reported. Schemas and channels also come from
    the summary section when it is whole, so messages whose channel record was damaged keep
    their topic.
    """

    def __init__(self, path: Path, types: _Types, report: ReadReport) -> None:
        self.path = path
        self.types = types
        self.report = report
        self.schemas: dict[int, tuple[str, str, str]] = {}
        self.channels: dict[int, tuple[str, int]] = {}  # id: (topic, schema id)
        self.custom_data: dict[str, str] = {}
        self.size = 0
        self.data_end = False
        self.damaged: list[tuple[int, int | None, str]] = []  # (from byte, resumed at or None, why)
        self.chunks: dict[int, int] = {}  # chunk record offset: record length
        self.unknown_channel = 0
        self.summary_problem: str | None = None
        self.summary_chunks: list[tuple[int, int]] = []
        self.summary_count: int | None = None
        self.messages_read = 0
        self._defined: set[int] = set()  # schemas whose definition is registered

    # ------------------------------------------------------------------ one record
    def _check(self, buf: Any, pos: int, end: int) -> tuple[int, int, int]:
        """(opcode, body offset, body length) of the record at ``pos``; :class:`_Bad` if it cannot be one."""
        if pos + 9 > end:
            raise _Bad(f"a record header at byte {pos} is cut off")
        op = buf[pos]
        (length,) = _U64.unpack_from(buf, pos + 1)
        body = pos + 9
        if body + length > end:
            raise _Bad(f"the record at byte {pos} (opcode 0x{op:02x}) claims {length} bytes but only "
                       f"{end - body} follow")
        stop = body + length
        if op == 0x05:
            if length < 22:
                raise _Bad(f"a message record at byte {pos} is {length} bytes long")
        elif op == 0x06:
            if length < _CHUNK_HEAD + 12:
                raise _Bad(f"a chunk record at byte {pos} is {length} bytes long")
            q = _str_end(buf, body + _CHUNK_HEAD, stop)
            comp = bytes(buf[body + _CHUNK_HEAD + 4:q])
            if comp.decode("ascii", "replace") not in _COMPRESSIONS or q + 8 > stop:
                raise _Bad(f"the chunk at byte {pos} has an unknown compression")
            (csize,) = _U64.unpack_from(buf, q)
            if q + 8 + csize != stop:
                raise _Bad(f"the chunk at byte {pos} claims {csize} bytes of data in a {length}-byte record")
            if not comp and _U64.unpack_from(buf, body + 16)[0] != csize:
                raise _Bad(f"the uncompressed chunk at byte {pos} has two different sizes")
        elif op == 0x03:
            q = _str_end(buf, _str_end(buf, body + 2, stop), stop)
            if _str_end(buf, q, stop) != stop:
                raise _Bad(f"the schema record at byte {pos} does not parse")
        elif op == 0x04:
            q = _str_end(buf, _str_end(buf, body + 4, stop), stop)
            if q + 4 > stop or q + 4 + _U32.unpack_from(buf, q)[0] != stop:
                raise _Bad(f"the channel record at byte {pos} does not parse")
        elif op == 0x07:
            if length < 6 or _U32.unpack_from(buf, body + 2)[0] != length - 6 or (length - 6) % 16:
                raise _Bad(f"the message index at byte {pos} does not parse")
        elif op == 0x0C:
            q = _str_end(buf, body, stop)
            if q + 4 > stop or q + 4 + _U32.unpack_from(buf, q)[0] != stop:
                raise _Bad(f"the metadata record at byte {pos} does not parse")
        elif op == 0x0F:
            if length != 4:
                raise _Bad(f"the data-end record at byte {pos} is {length} bytes long")
        elif op not in _OPS:
            raise _Bad(f"unknown opcode 0x{op:02x} at byte {pos}")
        return op, body, length

    def _plausible(self, buf: Any, pos: int, end: int, depth: int) -> bool:
        """Whether whole records start at ``pos``: it and the ``depth - 1`` records after it parse."""
        for _ in range(depth):
            if pos == end or (pos + 8 == end and bytes(buf[pos:end]) == MCAP_MAGIC):
                return True
            try:
                op, body, length = self._check(buf, pos, end)
            except (_Bad, struct.error):
                return False
            if op == 0x05 and self.channels and _U16.unpack_from(buf, body)[0] not in self.channels:
                return False
            pos = body + length
        return True

    def _resync(self, buf: Any, start: int, end: int) -> int | None:
        pos = start
        while pos < end:
            m = _RESYNC.search(buf, pos, end)
            if m is None:
                return None
            pos = m.start()
            if self._plausible(buf, pos, end, 3):
                return pos
            pos += 1
        return None

    # ------------------------------------------------------------------ walking
    def _walk(self, buf: Any, start: int, end: int, base: int, top: bool, at_eof: bool) -> Iterator[RawMessage]:
        """The messages of the records in ``buf[start:end]`` (``base``: file offset of ``buf[0]``; ``at_eof``:
        ``end`` is the end of the file)."""
        pos = start
        while pos < end:
            if top and pos + 8 == end and bytes(buf[pos:end]) == MCAP_MAGIC:
                return
            try:
                op, body, length = self._check(buf, pos, end)
                stop = body + length
                if op == 0x03:
                    (sid,) = _U16.unpack_from(buf, body)
                    name, q = _string(buf, body + 2)
                    enc, q = _string(buf, q)
                    text, _ = _string(buf, q)
                    self.schemas[sid] = (name, enc, text)
                    self.types.add_definition(name, enc, text)
                    self._defined.add(sid)
                elif op == 0x04:
                    cid, sid = struct.unpack_from("<HH", buf, body)
                    topic, _ = _string(buf, body + 4)
                    self.channels[cid] = (topic, sid)
                elif op == 0x05:
                    (cid,) = _U16.unpack_from(buf, body)
                    (log_time,) = _U64.unpack_from(buf, body + 6)
                    channel = self.channels.get(cid)
                    if channel is None:
                        self.unknown_channel += 1
                    else:
                        self.messages_read += 1
                        yield RawMessage(channel[0], self._msgtype(channel[1]), log_time, bytes(buf[body + 22:stop]))
                elif op == 0x06:
                    if not top:
                        raise _Bad(f"a chunk inside the chunk at byte {base}")
                    q = _str_end(buf, body + _CHUNK_HEAD, stop)
                    comp = bytes(buf[body + _CHUNK_HEAD + 4:q]).decode()
                    self.chunks[base + pos] = length
                    if comp:
                        try:
                            inner = _decompress(bytes(buf[q + 8:stop]), comp, 0)
                        except Exception as exc:
                            raise _Bad(f"the chunk at byte {base + pos} cannot be decompressed ({exc})") from exc
                        yield from self._walk(inner, 0, len(inner), base + pos, False, False)
                    else:
                        yield from self._walk(buf, q + 8, stop, base, False, False)
                elif op == 0x0C:
                    self._metadata(buf, body, stop)
                elif op == 0x0F and top:
                    self.data_end = True
                    return
            except (_Bad, struct.error, UnicodeDecodeError) as exc:
                why = str(exc) if isinstance(exc, _Bad) else f"a corrupt record at byte {base + pos} ({exc})"
                if top and pos + 9 <= end and buf[pos] == 0x06:
                    # A chunk cut off by the end of the file (a killed writer): its whole records count.
                    data = self._cut_chunk_data(buf, pos, end)
                    if data is not None:
                        yield from self._walk(buf, data, end, base, False, True)
                        return
                nxt = self._resync(buf, pos + 1, end)
                # A message whose length is damaged (records start again after it, or its chunk ends):
                # kept. One the end of the file cuts off is lost.
                salvaged = self._salvage(buf, pos, end if nxt is None else nxt) if nxt or not at_eof else None
                if salvaged is not None:
                    yield salvaged
                if nxt is None:
                    self.damaged.append((base + pos, None if at_eof else base + end, why))
                    return
                self.damaged.append((base + pos, base + nxt, why))
                pos = nxt
                continue
            pos = stop
        if top and not self.data_end:
            self.damaged.append((base + end, None, "the file ends without its data-end record (the writer did "
                                                   "not close it)"))

    def _salvage(self, buf: Any, pos: int, stop: int) -> RawMessage | None:
        """A message record whose length is damaged: its header and the bytes up to where records start again."""
        if buf[pos] != 0x05 or pos + 9 + 22 > stop:
            return None
        body = pos + 9
        channel = self.channels.get(_U16.unpack_from(buf, body)[0])
        if channel is None:
            return None
        self.messages_read += 1
        return RawMessage(channel[0], self._msgtype(channel[1]),
                          _U64.unpack_from(buf, body + 6)[0], bytes(buf[body + 22:stop]))

    def _cut_chunk_data(self, buf: Any, pos: int, end: int) -> int | None:
        """Where the records of an uncompressed chunk that the end of the file cuts off start, if it is one."""
        body = pos + 9
        try:
            (length,) = _U64.unpack_from(buf, pos + 1)
            q = _str_end(buf, body + _CHUNK_HEAD, end)
        except (_Bad, struct.error):
            return None
        if body + length <= end or q != body + _CHUNK_HEAD + 4 or q + 8 > end:
            return None
        return q + 8 if self._plausible(buf, q + 8, end, 2) else None

    def _metadata(self, buf: Any, body: int, stop: int) -> None:
        """custom_data from the 'rosbag2' metadata record (rosbags writes the bag's metadata there)."""
        name, q = _string(buf, body)
        if name != "rosbag2":
            return
        q += 4
        while q < stop:
            key, q = _string(buf, q)
            value, q = _string(buf, q)
            if key == "serialized_metadata":
                try:
                    info = yaml.safe_load(value)
                    custom = info.get("custom_data") if isinstance(info, dict) else None
                except yaml.YAMLError:
                    custom = None
                if isinstance(custom, dict):
                    self.custom_data = {str(k): str(v) for k, v in custom.items()}

    def _read_summary(self, buf: Any, size: int) -> None:
        """Schemas, channels, chunk index and message count from the summary section, if it is whole."""
        fpos = size - 8 - 29
        if fpos < 8 or bytes(buf[size - 8:size]) != MCAP_MAGIC or buf[fpos] != 0x02 \
                or _U64.unpack_from(buf, fpos + 1)[0] != 20:
            self.summary_problem = "no whole footer at the end of the file"
            return
        (start,) = _U64.unpack_from(buf, fpos + 9)
        if start == 0:
            self.summary_problem = "no summary section"
            return
        if not 8 <= start <= fpos:
            self.summary_problem = f"the footer points to byte {start}, outside the file"
            return
        pos = start
        schemas: dict[int, tuple[str, str, str]] = {}
        channels: dict[int, tuple[str, int]] = {}
        try:
            while pos < fpos:
                op, body, length = self._check(buf, pos, fpos)
                if op == 0x03:
                    (sid,) = _U16.unpack_from(buf, body)
                    name, q = _string(buf, body + 2)
                    enc, q = _string(buf, q)
                    schemas[sid] = (name, enc, _string(buf, q)[0])
                elif op == 0x04:
                    cid, sid = struct.unpack_from("<HH", buf, body)
                    channels[cid] = (_string(buf, body + 4)[0], sid)
                elif op == 0x08:
                    off, clen = struct.unpack_from("<QQ", buf, body + 16)
                    self.summary_chunks.append((off, clen))
                elif op == 0x0B:
                    (self.summary_count,) = _U64.unpack_from(buf, body)
                pos = body + length
        except (_Bad, struct.error, UnicodeDecodeError) as exc:
            self.summary_problem = f"the summary section does not parse ({exc})"
        for sid, schema in schemas.items():  # registered only if the data section's copy is lost: _msgtype
            self.schemas.setdefault(sid, schema)
        for cid, ch in channels.items():
            self.channels.setdefault(cid, ch)

    def _msgtype(self, sid: int) -> str:
        """The type name of schema ``sid``; its definition is registered from the summary's copy if the data
        section's was not read (a copy in the data section comes first, so a damaged summary cannot win)."""
        schema = self.schemas.get(sid)
        if schema is None:
            return ""
        if sid not in self._defined:
            self._defined.add(sid)
            self.types.add_definition(*schema)
        return schema[0]

    def summary_whole(self) -> bool:
        """Whether the summary section indexes exactly the chunks and messages the scan found."""
        return (self.summary_problem is None and self.summary_count == self.messages_read + self.unknown_channel
                and sorted(self.summary_chunks) == sorted((o, n + 9) for o, n in self.chunks.items()))

    # ------------------------------------------------------------------ the file
    def messages(self) -> Iterator[RawMessage]:
        self.size = size = self.path.stat().st_size
        name = self.path.name
        if size < len(MCAP_MAGIC):
            self.report.problems.append(f"{name}: {size} bytes, too short to be MCAP")
            return
        with self.path.open("rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            magic = bytes(buf[:8]) == MCAP_MAGIC
            self._read_summary(buf, size)
            try:
                yield from self._walk(buf, 8 if magic else 0, size, 0, True, True)
            finally:
                lost = 0
                for start, resumed, _ in self.damaged:
                    lost += max(min(size if resumed is None else resumed, size) - min(start, size), 0)
                self.report.bytes_read += max(size - lost, 0) if magic or self.messages_read else 0
                if not magic:
                    self.report.problems.append(
                        f"{name}: not an MCAP file (bad magic bytes)" if not self.messages_read else
                        f"{name}: bad magic bytes at the start; {self.messages_read} messages found by scanning")
                self._report(name, size)

    def _report(self, name: str, size: int) -> None:
        probs = self.report.problems
        shown = 0
        for start, resumed, why in self.damaged:
            if resumed is None:
                probs.append(f"{name}: stopped at byte {start} of {size}: {why}")
            elif shown < 5:
                probs.append(f"{name}: bytes {start} to {resumed} are damaged ({why}): skipped, read on after them")
            shown += resumed is not None
        if shown > 5:
            probs.append(f"{name}: {shown - 5} more damaged ranges skipped")
        if self.unknown_channel:
            probs.append(f"{name}: {self.unknown_channel} messages on channels with no readable channel record: "
                         "skipped")


# ---------------------------------------------------------------------- sqlite3
SQLITE_SIDE_FILES = ("-journal", "-wal", "-shm")
_ROW = "SELECT id, topic_id, timestamp, data FROM messages"
_MAX_MISSES = 1000  # ids probed one by one after a damaged page before jumping further


class _SqliteScan:
    """Every message row sqlite can still read, in id order.

    A file cut short (its header counts more pages than it holds) is opened with
    ``writable_schema`` (read only), as sqlite reads what is left only then. After a damaged
    page the rows are looked up by id one by one, then at growing steps, so the rows after
    the damage are read too. A killed writer's journal is rolled back on a copy; the input
    is never written.
    """

    def __init__(self, path: Path, types: _Types, report: ReadReport) -> None:
        self.path = path
        self.types = types
        self.report = report
        self.custom_data: dict[str, str] = {}
        self.whole = False
        self.messages_read = 0
        self.unreadable = 0

    def messages(self) -> Iterator[RawMessage]:
        tmp: tempfile.TemporaryDirectory[str] | None = None
        path = src = self.path
        side = [path.with_name(path.name + s) for s in SQLITE_SIDE_FILES if path.with_name(path.name + s).exists()]
        if side:  # a killed writer: roll back on a copy, never touch the input
            tmp = tempfile.TemporaryDirectory()
            src = Path(tmp.name) / path.name
            for f in (path, *side):
                shutil.copy2(f, Path(tmp.name) / f.name)
        try:
            conn = sqlite3.connect(f"file:{src}?mode={'rw' if tmp else 'ro'}", uri=True)
        except sqlite3.DatabaseError as exc:
            self.report.problems.append(f"{path.name}: cannot open as sqlite3: {exc}")
            return
        try:
            yield from self._read(conn, bool(side))
        finally:
            conn.close()
            if tmp is not None:
                tmp.cleanup()

    def _read(self, conn: sqlite3.Connection, journal: bool) -> Iterator[RawMessage]:
        name = self.path.name
        try:
            conn.execute("PRAGMA writable_schema=ON")
            tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            if "message_definitions" in tables:
                for typ, enc, text in conn.execute(
                        "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"):
                    self.types.add_definition(typ, enc, text)
            topics = {tid: (t, typ) for tid, t, typ in conn.execute("SELECT id, name, type FROM topics")}
        except sqlite3.DatabaseError as exc:
            self.report.problems.append(f"{name}: cannot read as a bag's sqlite3 database: {exc}")
            return
        if "metadata" in tables:
            try:
                row = conn.execute("SELECT metadata FROM metadata ORDER BY id DESC LIMIT 1").fetchone()
                info = yaml.safe_load(row[0]) if row else None
                custom = info.get("custom_data") if isinstance(info, dict) else None
                if isinstance(custom, dict):
                    self.custom_data = {str(k): str(v) for k, v in custom.items()}
            except (sqlite3.DatabaseError, yaml.YAMLError, TypeError):
                pass
        last = 0
        error: sqlite3.DatabaseError | None = None
        data_bytes = 0
        try:
            for row in conn.execute(_ROW + " ORDER BY id"):
                last = row[0]
                data_bytes += len(row[3] or b"")
                yield from self._message(topics, row)
        except sqlite3.DatabaseError as exc:
            error = exc
        if error is None:
            try:
                self.whole = not journal and conn.execute("PRAGMA quick_check").fetchone()[0] == "ok"
            except sqlite3.DatabaseError:
                self.whole = False
            self.report.bytes_read += self.path.stat().st_size
            if not self.whole:
                self.report.problems.append(f"{name}: sqlite3 quick_check finds the database damaged")
            return
        before = self.messages_read
        for row in self._after_damage(conn, last):
            data_bytes += len(row[3] or b"")
            yield from self._message(topics, row)
        self.report.bytes_read += min(data_bytes, self.path.stat().st_size)
        self.report.problems.append(f"{name}: sqlite3 error after message id {last}: {error}; "
                                    f"{self.messages_read - before} more messages read by id after it"
                                    + (f"; {self.unreadable} rows have no readable data" if self.unreadable else ""))

    def _message(self, topics: dict[int, tuple[str, str]], row: tuple[Any, ...]) -> Iterator[RawMessage]:
        topic, typ = topics.get(row[1], ("", ""))
        if not isinstance(row[3], bytes) or not isinstance(row[2], int):  # a row whose pages are gone
            self.unreadable += 1
        elif topic:
            self.messages_read += 1
            yield RawMessage(topic, typ, row[2], bytes(row[3]))

    @staticmethod
    def _after_damage(conn: sqlite3.Connection, last: int) -> Iterator[tuple[Any, ...]]:
        """The rows after id ``last`` that sqlite can still reach, in id order."""
        def one(sql: str, arg: int) -> tuple[Any, ...] | None:
            try:
                row: tuple[Any, ...] | None = conn.execute(sql, (arg,)).fetchone()
                return row
            except sqlite3.DatabaseError:
                return None

        cand, misses, step = last + 1, 0, _MAX_MISSES
        while cand < 2**62:
            row = one(_ROW + " WHERE id = ?", cand) if misses < _MAX_MISSES else \
                one(_ROW + " WHERE id >= ? ORDER BY id LIMIT 1", cand)
            if row is None:
                if misses < _MAX_MISSES:
                    misses, cand = misses + 1, cand + 1
                else:
                    cand, step = cand + step, step * 2
                continue
            yield row
            cand, misses, step = row[0] + 1, 0, _MAX_MISSES
            try:  # the pages after it may be whole again: read on in order
                for row in conn.execute(_ROW + " WHERE id >= ? ORDER BY id", (cand,)):
                    yield row
                    cand = row[0] + 1
            except sqlite3.DatabaseError:
                pass


# ---------------------------------------------------------------------- API
def scanner(f: Path, types: _Types, report: ReadReport) -> _McapScan | _SqliteScan:
    """The reader of one storage file of a bag."""
    return _SqliteScan(f, types, report) if f.suffix == ".db3" else _McapScan(f, types, report)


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
            yield from scanner(f, self.types, self.report).messages()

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

