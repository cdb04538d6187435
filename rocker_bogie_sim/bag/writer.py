""":class:`BagWriter`: a rosbag2 bag (MCAP or sqlite3) written with rosbags, split on request.

Layout of a bag folder ``DIR`` (named NAME): ``DIR/NAME_0.mcap``, ``DIR/NAME_1.mcap``, ... and
one ``DIR/metadata.yaml`` listing them all, as ``ros2 bag record`` with splitting writes it.
The file being written lives in ``DIR/NAME_<i>/`` until it is closed (rosbags writes one
storage file per folder); the tolerant reader (:mod:`.reader`) finds it there too.

Every ``flush_interval_s`` the pending MCAP chunk is closed and written to the file (sqlite3:
the transaction is committed), so a writer killed with SIGKILL leaves every message older
than that readable. What a SIGKILL loses: the messages since the last flush, the file's
summary section (MCAP index) and metadata.yaml; :func:`.reader.read_bag` reads such a bag by
scanning, and :func:`reindex` writes its metadata.yaml again.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from ..errors import PathError, RockerBogieError
from ..paths import check_output_dir
from .types import default_typestore

STORAGES = ("mcap", "sqlite3")
SUFFIX = {"mcap": ".mcap", "sqlite3": ".db3"}
RECORD_OVERHEAD_BYTES = 31
"""MCAP bytes per message besides its data (opcode, length, channel, sequence, two stamps)."""


class BagWriteError(RockerBogieError):
    """The bag cannot be written."""


class BagWriter:
    """Write messages to a rosbag2 bag folder.

    ``split_size_bytes`` / ``split_duration_s`` start a new file once the current one holds
    that many bytes of messages or spans that long (message timestamps).
    """

    def __init__(self, path: str | Path, storage: str = "mcap", store: Any = None,
                 split_size_bytes: int | None = None, split_duration_s: float | None = None,
                 flush_interval_s: float | None = 1.0, custom_data: dict[str, str] | None = None) -> None:
        if storage not in STORAGES:
            raise BagWriteError(f"unknown storage '{storage}'; use one of {', '.join(STORAGES)}")
        if split_size_bytes is not None and split_size_bytes <= 0:
            raise BagWriteError(f"split size {split_size_bytes} must be positive")
        if split_duration_s is not None and not split_duration_s > 0:
            raise BagWriteError(f"split duration {split_duration_s} s must be positive")
        self.path = Path(path)
        try:
            check_output_dir(self.path, "bag folder", empty=True)
            self.path.mkdir(parents=True, exist_ok=True)
        except PathError as exc:
            raise BagWriteError(f"{exc}: not overwriting a bag" if "not empty" in str(exc) else str(exc)) from None
        except OSError as exc:
            raise BagWriteError(f"bag folder {self.path}: {exc.strerror or exc}") from None
        self.storage = storage
        self.store = store if store is not None else default_typestore()
        self.split_size = split_size_bytes
        self.split_ns = None if split_duration_s is None else int(split_duration_s * 1e9)
        self.flush_interval = flush_interval_s
        self.custom_data = dict(custom_data or {})
        self.topics: dict[str, tuple[str, Sequence[Any]]] = {}
        self.counts: dict[str, int] = {}
        self._files: list[dict[str, Any]] = []  # metadata of closed files
        self._writer: Any = None
        self._conns: dict[str, Any] = {}
        self._index = -1
        self._bytes = 0
        self._t0: int | None = None
        self._last_flush = time.monotonic()
        self.closed = False

    def _ensure_open(self) -> None:
        # Opened at first use, so that a writer thread owns the storage (sqlite3 objects are
        # bound to the thread that made them).
        if self._writer is None and not self.closed:
            self._open_next()

    # ------------------------------------------------------------------ files
    @property
    def name(self) -> str:
        return self.path.name

    def _open_next(self) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        self._index += 1
        plugin = StoragePlugin.MCAP if self.storage == "mcap" else StoragePlugin.SQLITE3
        self._writer = Writer(self.path / f"{self.name}_{self._index}", version=9, storage_plugin=plugin)
        for key, value in self.custom_data.items():
            self._writer.set_custom_data(key, value)
        self._writer.open()
        self._conns = {}
        for topic, (msgtype, qos) in self.topics.items():
            self._conns[topic] = self._writer.add_connection(topic, msgtype, typestore=self.store,
                                                             offered_qos_profiles=qos)
        self._bytes = 0
        self._t0 = None

    def _close_current(self) -> None:
        w, self._writer = self._writer, None
        if w is None:
            return
        w.close()
        sub = w.path
        meta = yaml.safe_load((sub / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        for entry in meta["files"]:
            src = sub / entry["path"]
            src.replace(self.path / entry["path"])
        meta["_topics"] = meta["topics_with_message_count"]
        self._files.append(meta)
        shutil.rmtree(sub)

    # ------------------------------------------------------------------ writing
    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Any] = ()) -> None:
        """Register a topic (its type must be in the typestore)."""
        if topic in self.topics:
            if self.topics[topic][0] != msgtype:
                raise BagWriteError(f"topic {topic} is already in the bag as {self.topics[topic][0]}, not {msgtype}")
            return
        if msgtype not in self.store.fielddefs:
            raise BagWriteError(f"message type {msgtype} of {topic} is not in the typestore")
        self._ensure_open()
        self.topics[topic] = (msgtype, tuple(qos))
        self.counts[topic] = 0
        self._conns[topic] = self._writer.add_connection(topic, msgtype, typestore=self.store,
                                                         offered_qos_profiles=qos)

    def write(self, topic: str, timestamp_ns: int, msg: Any) -> int:
        """Serialise ``msg`` (a rosbags message of the topic's type) and write it; returns its size."""
        data = self.store.serialize_cdr(msg, self.topics[topic][0])
        self.write_raw(topic, timestamp_ns, data)
        return len(data)

    def write_raw(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        self._ensure_open()
        if self._t0 is not None and (
                (self.split_size is not None and self._bytes >= self.split_size)
                or (self.split_ns is not None and timestamp_ns - self._t0 >= self.split_ns)):
            self._close_current()
            self._open_next()
        if self._t0 is None:
            self._t0 = timestamp_ns
        self._writer.write(self._conns[topic], timestamp_ns, data)
        self._bytes += len(data) + RECORD_OVERHEAD_BYTES
        self.counts[topic] += 1
        if self.flush_interval is not None and time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def split_now(self) -> None:
        """Close the current file; the next message starts a new one."""
        if self._writer is not None and self._t0 is not None:
            self._close_current()
            self._open_next()

    def flush(self) -> None:
        """Write what is pending to the file: a killed writer loses nothing older than this."""
        self._last_flush = time.monotonic()
        st = getattr(self._writer, "storage", None)
        if st is None:
            return
        if self.storage == "mcap":
            chunk = getattr(st, "chunk", None)
            if chunk is not None and chunk.msgs:
                st.close_chunk()
            st.bio.flush()
        else:
            st.conn.commit()

    @property
    def file_index(self) -> int:
        """Index of the file being written (NAME_<index>), -1 before the first."""
        return self._index

    @property
    def file_count(self) -> int:
        return len(self._files) + (self._writer is not None)

    def close(self, custom_data: dict[str, str] | None = None) -> dict[str, Any]:
        """Close the last file and write metadata.yaml for all of them; returns that metadata.

        ``custom_data`` is added to metadata.yaml's custom_data (e.g. the recorder's drop counts).
        """
        if self.closed:
            return yaml.safe_load((self.path / "metadata.yaml").read_text())
        self._ensure_open()
        self._close_current()
        self.closed = True
        return write_metadata(self.path, self._files, custom_data)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_metadata(path: Path, files: list[dict[str, Any]],
                   custom_data: dict[str, str] | None = None) -> dict[str, Any]:
    """One metadata.yaml for the files of a split bag, from each file's own metadata."""
    first = files[0]
    starts = [f["starting_time"]["nanoseconds_since_epoch"] for f in files if f["message_count"]]
    ends = [f["starting_time"]["nanoseconds_since_epoch"] + f["duration"]["nanoseconds"]
            for f in files if f["message_count"]]
    start = min(starts) if starts else 0
    counts: dict[str, int] = {}
    topic_meta: dict[str, dict[str, Any]] = {}
    for f in files:
        for t in f["_topics"]:
            name = t["topic_metadata"]["name"]
            topic_meta.setdefault(name, t["topic_metadata"])
            counts[name] = counts.get(name, 0) + t["message_count"]
    info = {k: v for k, v in first.items() if not k.startswith("_")}
    info.update({
        "relative_file_paths": [e["path"] for f in files for e in f["files"]],
        "files": [e for f in files for e in f["files"]],
        "starting_time": {"nanoseconds_since_epoch": start},
        "duration": {"nanoseconds": (max(ends) - start) if ends else 0},
        "message_count": sum(counts.values()),
        "topics_with_message_count": [{"topic_metadata": topic_meta[n], "message_count": counts[n]}
                                      for n in topic_meta],
    })
    if custom_data:
        info["custom_data"] = {**(info.get("custom_data") or {}), **custom_data}
    meta = {"rosbag2_bagfile_information": info}
    tmp = path / "metadata.yaml.tmp"
    tmp.write_text(yaml.safe_dump(meta, default_flow_style=False, sort_keys=False))
    tmp.replace(path / "metadata.yaml")
    return meta
