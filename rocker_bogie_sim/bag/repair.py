"""``reindex``: a bag rewritten whole from every message that can be read of it; the original is kept.

The messages are read by the tolerant reader (:mod:`.reader`: MCAP scanned record by record,
past damaged bytes; sqlite3 as far as sqlite can still read it, row by row after a damaged
page) and written into new, complete files (MCAP summary and index, or a closed sqlite3
database) with one metadata.yaml; custom_data is kept. Nothing of the user's is deleted,
shortened or moved out of the bag folder: each original file (and metadata.yaml, and a
sqlite3 journal) is renamed to ``NAME.orig`` beside its repaired copy only once the copy is
complete. A bag that is already whole (every file scanned to its end, its index and
metadata.yaml agreeing with what was read) is left as it is.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..paths import check_input, kind
from .reader import SQLITE_SIDE_FILES, BagReadError, ReadReport, _McapScan, _Types, scanner, storage_files
from .writer import BagWriteError, BagWriter

ORIG = ".orig"


@dataclass
class ReindexResult:
    folder: Path
    messages: int
    files: int
    rewritten: bool
    meta: dict[str, Any]
    kept: list[Path] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    skipped: int = 0


def bag_folder(path: str | Path) -> Path:
    """The bag folder to reindex: ``path`` itself, or the one bag in a run folder (runs/<time>/bag)."""
    p = Path(path)
    if kind(p) == "file":
        raise BagReadError(f"{p}: a file, not a bag folder (reindex the folder that holds it: {p.parent})")
    check_input(p, "")
    if storage_files(p):
        return p
    subs = sorted(d for d in p.iterdir() if d.is_dir() and ((d / "metadata.yaml").is_file() or storage_files(d)))
    if len(subs) == 1 and storage_files(subs[0]):
        return subs[0]
    if len(subs) > 1:
        raise BagReadError(f"{p} holds {len(subs)} bags ({', '.join(d.name for d in subs)}): name one")
    raise BagReadError(f"{p}: no .mcap or .db3 files in this folder (is it a bag?)")


def _old_metadata(folder: Path) -> dict[str, Any] | None:
    try:
        meta = yaml.safe_load((folder / "metadata.yaml").read_text())
        info = meta["rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, TypeError, KeyError, UnicodeDecodeError):
        return None
    return info if isinstance(info, dict) else None


def _keep(f: Path) -> Path:
    """Rename ``f`` to ``f.orig`` (``f.orig.1``, ... if that exists): never overwrite what is there."""
    dest = f.with_name(f.name + ORIG)
    k = 0
    while dest.exists() or dest.is_symlink():
        k += 1
        dest = f.with_name(f"{f.name}{ORIG}.{k}")
    f.rename(dest)
    return dest


def reindex(path: str | Path) -> ReindexResult:
    """Rewrite the bag at ``path`` (a bag folder, or a run folder holding one) from what can be read of it."""
    folder = bag_folder(path)
    files = storage_files(folder)
    if len({f.suffix for f in files}) > 1:
        raise BagReadError(f"{folder}: holds both .mcap and .db3 files: not one bag")
    old = _old_metadata(folder)
    types = _Types()
    report = ReadReport(files=files, bytes_total=sum(f.stat().st_size for f in files), has_metadata=old is not None)
    tmp_root = folder / f".reindex-{os.getpid()}"
    try:
        tmp_root.mkdir()
    except OSError as exc:
        raise BagWriteError(f"{folder}: cannot write the repaired bag here: {exc.strerror or exc}") from None
    written = skipped = 0
    scans: list[Any] = []
    names: dict[str, str] = {}  # repaired file: the name of the original it was read from
    try:
        out = BagWriter(tmp_root / folder.name, storage="sqlite3" if files[0].suffix == ".db3" else "mcap",
                        store=types.store, flush_interval_s=None)
        for i, f in enumerate(files):
            if i:
                out.split_now()
            scan = scanner(f, types, report)
            scans.append(scan)
            first = True
            for m in scan.messages():
                if not m.msgtype or not types.ensure(m.msgtype):
                    skipped += 1
                    continue
                out.add_topic(m.topic, m.msgtype)
                if first:
                    names.setdefault(f"{folder.name}_{out.file_index}{f.suffix}", f.name)
                    first = False
                out.write_raw(m.topic, m.timestamp, m.data)
                written += 1
        report.messages = written + skipped
        report.problems.extend(types.notes)
        if skipped:
            report.problems.append(f"{skipped} messages of types with no definition in the bag or the "
                                   "typestore cannot be rewritten: they stay only in the original")
        if written == 0:
            raise BagReadError(f"{folder}: no message could be read: {'; '.join(report.problems) or 'empty bag'}")
        custom = (old or {}).get("custom_data")
        if not isinstance(custom, dict):
            custom = next((s.custom_data for s in scans if s.custom_data), None)
        whole = (old is not None and not report.problems and old.get("message_count") == written
                 and list(old.get("relative_file_paths") or []) == [f.name for f in files]
                 and all(s.data_end and s.summary_whole() if isinstance(s, _McapScan) else s.whole for s in scans))
        meta = out.close(custom_data={str(k): str(v) for k, v in (custom or {}).items()})
    except OSError as exc:  # a full disk: the original is as it was
        shutil.rmtree(tmp_root, ignore_errors=True)  # only what this call wrote
        raise BagWriteError(f"{folder}: writing the repaired bag failed ({exc.strerror or exc}); nothing of the "
                            "original was changed") from None
    except BaseException:
        shutil.rmtree(tmp_root, ignore_errors=True)
        raise
    if whole:
        shutil.rmtree(tmp_root)
        return ReindexResult(folder, written, len(files), False, {"rosbag2_bagfile_information": old})
    meta = _rename(tmp_root / folder.name, meta, names)
    return _commit(folder, files, tmp_root, meta, written, report.problems, skipped)


def _rename(new_dir: Path, meta: dict[str, Any], names: dict[str, str]) -> dict[str, Any]:
    """Each repaired file takes the name of its original (the bag folder may have been renamed)."""
    info = meta["rosbag2_bagfile_information"]
    current = list(info["relative_file_paths"])
    wanted = [names.get(n, n) for n in current]
    if wanted == current or len(set(wanted)) != len(wanted):
        return meta
    for n, w in zip(current, wanted, strict=True):
        (new_dir / n).rename(new_dir / f".{w}")
    for w in wanted:
        (new_dir / f".{w}").rename(new_dir / w)
    info["relative_file_paths"] = wanted
    for e in info["files"]:
        e["path"] = names.get(e["path"], e["path"])
    (new_dir / "metadata.yaml").write_text(yaml.safe_dump(meta, default_flow_style=False, sort_keys=False))
    return meta


def _commit(folder: Path, files: list[Path], tmp_root: Path, meta: dict[str, Any], written: int,
            problems: list[str], skipped: int) -> ReindexResult:
    """The originals become NAME.orig, then the repaired files take their place."""
    new_dir = tmp_root / folder.name
    kept = []
    originals = [*files, *(f.with_name(f.name + s) for f in files for s in SQLITE_SIDE_FILES)]
    for f in [*originals, folder / "metadata.yaml"]:
        if f.exists():
            kept.append(_keep(f))
    for new in sorted(new_dir.iterdir()):
        target = folder / new.name
        if target.exists():
            kept.append(_keep(target))
        new.rename(target)
    new_dir.rmdir()
    tmp_root.rmdir()
    n_files = len(meta["rosbag2_bagfile_information"]["relative_file_paths"])
    return ReindexResult(folder, written, n_files, True, meta, kept, problems, skipped)
