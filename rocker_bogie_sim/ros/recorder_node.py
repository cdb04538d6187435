"""The ``recorder`` node: the project's topics (or a chosen list) into a rosbag2 bag, with rosbags.

    recorder [-o DIR] [--storage mcap|sqlite3] [--topics T ...] [--split-size MB]
             [--split-duration S] [--queue-size N] [--ros-args ...]

The subscription callbacks only stamp each message with its receive time and put it on a
bounded queue; one writer thread converts it to rosbags' classes (field by field, from the
typestore built from rocker_bogie_msgs' installed ``.msg`` texts), serialises it with rosbags
and writes it. A full queue drops the message and counts the drop; drops are reported at
the end and written to metadata.yaml (custom_data). A topic enters the bag with its first
message.

Stopping: SIGINT or SIGTERM stop the subscriptions, the writer thread drains the queue and
the bag is closed (summary, index, metadata.yaml): what was received is in the bag, so at
most a message in flight per topic is lost. SIGKILL: the writer flushes every
``--flush-interval`` seconds (an MCAP chunk written out, an sqlite3 commit), so the bag
keeps everything up to the last flush; lost are the last interval's messages, the queue,
the MCAP summary and metadata.yaml. ``rocker-bogie analyze`` reads such a bag by scanning
it and ``rocker-bogie reindex DIR`` writes its metadata.yaml.
"""

from __future__ import annotations

import argparse
import importlib
import math
import queue
import signal
import sys
import threading
import time
from datetime import datetime
from pathlib import Path
from typing import Any

from . import ensure_ament_environment

ensure_ament_environment()

from rclpy.exceptions import NameValidationException  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.validate_topic_name import validate_topic_name  # noqa: E402

from ..bag.convert import Converter  # noqa: E402
from ..bag.types import LATCHED_TOPICS, PLANT_TOPICS, default_typestore, ensure_type  # noqa: E402
from ..bag.writer import STORAGES, BagWriteError, BagWriter  # noqa: E402
from ..errors import RockerBogieError  # noqa: E402
from ..paths import check_output_dir  # noqa: E402
from .spin import STARTUP_ERRORS, OneLineParser, init, startup_problem, without_ros_args  # noqa: E402

_STOP = object()
DISCOVERY_PERIOD_S = 0.5


class RecorderConfigError(RockerBogieError):
    """A recorder option is invalid."""


def message_class(msgtype: str) -> Any:
    """The rclpy class of 'pkg/msg/Name'."""
    pkg, sub, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{sub}"), name)
    except (ImportError, AttributeError) as exc:
        raise RecorderConfigError(f"message type {msgtype} is not installed ({exc})") from exc


def parse_args(argv: list[str]) -> argparse.Namespace:
    ap = OneLineParser(prog="recorder", description=__doc__.split("\n\n")[0],
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--output", metavar="DIR", help="bag folder (default: rosbag2_<date-time>)")
    ap.add_argument("-s", "--storage", choices=STORAGES, default="mcap", help="storage (default: mcap)")
    ap.add_argument("--topics", nargs="+", metavar="TOPIC",
                    help="topics to record (default: the plant's and controller's: "
                         + ", ".join(PLANT_TOPICS) + "); types of others are discovered")
    ap.add_argument("--split-size", type=float, metavar="MB", help="start a new file after MB megabytes")
    ap.add_argument("--split-duration", type=float, metavar="S", help="start a new file after S seconds")
    ap.add_argument("--queue-size", type=int, default=10000, metavar="N",
                    help="messages the writer queue holds before it drops (default 10000)")
    ap.add_argument("--flush-interval", type=float, default=1.0, metavar="S",
                    help="write pending data to the file every S seconds (default 1)")
    ap.add_argument("--meta", nargs="+", default=[], metavar="KEY=VALUE",
                    help="custom_data for metadata.yaml (e.g. terrain=SPEC, which analyze draws)")
    ap.add_argument("--executor", choices=("events", "single"), default="events",
                    help="rclpy executor: the C++ events executor (default) or the single-threaded one")
    ap.add_argument("--depth", type=int, default=1000, metavar="N", help="subscription depth (default 1000)")
    args = ap.parse_args(argv)
    for item in args.meta:
        if "=" not in item or not item.split("=", 1)[0]:
            ap.error(f"--meta {item!r}: use KEY=VALUE")
    if args.queue_size < 1:
        ap.error("--queue-size must be at least 1")
    if not 0.01 <= args.flush_interval <= 3600:
        ap.error("--flush-interval must be 0.01 ... 3600 s")
    for opt in ("split_size", "split_duration"):
        v = getattr(args, opt)
        if v is not None and not 0 < v < math.inf:
            ap.error(f"--{opt.replace('_', '-')} must be positive")
    if not 1 <= args.depth <= 1000000:
        ap.error(f"--depth {args.depth}: must be 1 ... 1000000")
    for topic in args.topics or []:
        try:
            validate_topic_name(topic)
        except NameValidationException as exc:
            ap.error(f"--topics {topic!r}: {startup_problem(exc)}")
    return args


class RecorderNode(Node):
    def __init__(self, opts: argparse.Namespace) -> None:
        self.opts = opts
        out = Path(opts.output or f"rosbag2_{datetime.now().strftime('%Y_%m_%d-%H_%M_%S')}")
        self.store = default_typestore()
        self.convert = Converter(self.store)
        try:  # before the node exists: a bad output folder is refused without starting DDS
            self.bag = BagWriter(out, storage=opts.storage, store=self.store,
                                 split_size_bytes=None if opts.split_size is None else int(opts.split_size * 1e6),
                                 split_duration_s=opts.split_duration, flush_interval_s=opts.flush_interval,
                                 custom_data=dict(item.split("=", 1) for item in opts.meta))
        except BagWriteError as exc:
            raise RecorderConfigError(str(exc)) from exc
        super().__init__("recorder")
        self.queue: queue.Queue[Any] = queue.Queue(maxsize=opts.queue_size)
        self.received: dict[str, int] = {}
        self.drops: dict[str, int] = {}
        self.written: dict[str, int] = {}
        self.high_water = 0
        self.write_error: str | None = None
        self.metadata: dict[str, Any] | None = None
        self._types: dict[str, str] = {}
        self._subs: dict[str, Any] = {}
        self._accepting = True
        self._closed = False
        wanted = opts.topics or list(PLANT_TOPICS)
        self._pending: list[str] = []
        for topic in wanted:
            full = self.resolve_topic_name(topic)
            msgtype = PLANT_TOPICS.get(full)
            if msgtype is not None:
                self._subscribe(full, msgtype)
            else:
                self._pending.append(full)
        self._discovery = self.create_timer(DISCOVERY_PERIOD_S, self._discover) if self._pending else None
        self._thread = threading.Thread(target=self._writer_loop, name="bag-writer", daemon=True)
        self._thread.start()
        print(f"recorder: recording {', '.join(self._subs) or '(none yet)'}"
              + (f"; waiting for {', '.join(self._pending)}" if self._pending else "")
              + f" to {self.bag.path} ({opts.storage})", flush=True)

    # ----------------------------------------------------------------- subscriptions
    def _subscribe(self, topic: str, msgtype: str, best_effort: bool = False) -> None:
        ensure_type(self.store, msgtype)
        cls = message_class(msgtype)
        self._types[topic] = msgtype
        self.received[topic] = self.drops[topic] = self.written[topic] = 0
        qos = QoSProfile(depth=self.opts.depth, reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                         else ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if topic in LATCHED_TOPICS
                         else DurabilityPolicy.VOLATILE)
        def callback(m: Any, t: str = topic) -> None:
            self._on_message(t, m)

        self._subs[topic] = self.create_subscription(cls, topic, callback, qos)

    def _discover(self) -> None:
        known = dict(self.get_topic_names_and_types())
        for topic in list(self._pending):
            types = known.get(topic)
            if not types:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            best_effort = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                                              for i in infos)
            try:
                self._subscribe(topic, types[0], best_effort)
            except RockerBogieError as exc:
                self.get_logger().error(f"cannot record {topic}: {exc}")
            else:
                self.get_logger().info(f"recording {topic} ({types[0]})")
            self._pending.remove(topic)
        if not self._pending and self._discovery is not None:
            self._discovery.cancel()

    def _on_message(self, topic: str, msg: Any) -> None:
        if not self._accepting:
            return
        self.received[topic] += 1
        try:
            self.queue.put_nowait((topic, time.time_ns(), msg))
        except queue.Full:
            self.drops[topic] += 1
            if sum(self.drops.values()) == 1:
                self.get_logger().warning("writer queue full: dropping messages (counted)")
        else:
            self.high_water = max(self.high_water, self.queue.qsize())

    # ----------------------------------------------------------------- writer thread
    def _writer_loop(self) -> None:
        """Convert, serialise and write; on the stop marker close the bag (this thread owns it)."""
        added: set[str] = set()
        while True:
            try:
                item = self.queue.get(timeout=self.opts.flush_interval)
            except queue.Empty:
                item = None
            try:
                if item is None:
                    if self.write_error is None:
                        self.bag.flush()
                    continue
                if item is _STOP:
                    self._close_bag()
                    return
                if self.write_error is not None:
                    continue
                topic, stamp, msg = item
                msgtype = self._types[topic]
                if topic not in added:
                    self.bag.add_topic(topic, msgtype)
                    added.add(topic)
                self.bag.write(topic, stamp, self.convert(msgtype, msg))
                self.written[topic] += 1
            except Exception as exc:  # a full disk, an unconvertible message: stop writing, say so
                if self.write_error is None:
                    self.write_error = f"{type(exc).__name__}: {exc}"
                    print(f"recorder: error: writing failed: {self.write_error}; recording stopped",
                          file=sys.stderr, flush=True)
                if item is _STOP:
                    return

    def _close_bag(self) -> None:
        drops = {t: n for t, n in self.drops.items() if n}
        self.metadata = self.bag.close(custom_data={
            "recorder_drops": str(sum(drops.values())),
            **{f"recorder_drops{t.replace('/', '.')}": str(n) for t, n in drops.items()}})

    # ----------------------------------------------------------------- shutdown
    def stop(self) -> None:
        """Drain the queue and close the bag (metadata.yaml); signals are ignored while it closes."""
        if self._closed:
            return
        self._closed = True
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        self._accepting = False
        self.queue.put(_STOP)
        self._thread.join()
        if self.metadata is None:
            print(f"recorder: error: {self.bag.path} was not closed: {self.write_error}", file=sys.stderr, flush=True)
            return
        drops = {t: n for t, n in self.drops.items() if n}
        info = self.metadata["rosbag2_bagfile_information"]
        total = sum(self.written.values())
        print(f"recorder: closed {self.bag.path}: {total} messages on "
              f"{sum(1 for n in self.written.values() if n)} topics in {len(info['relative_file_paths'])} file(s); "
              f"dropped {sum(drops.values())}"
              + (f" ({', '.join(f'{t}: {n}' for t, n in drops.items())})" if drops else "")
              + f"; queue high-water {self.high_water} of {self.opts.queue_size}", flush=True)
        if self.write_error:
            print(f"recorder: error: {self.write_error}", file=sys.stderr, flush=True)


def make_executor(kind: str) -> Any:
    """rclpy's C++ events executor (a fraction of the CPU per message), else the single-threaded one."""
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:  # pragma: no cover - an rclpy without it
            pass
        else:
            return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def main(args: list[str] | None = None) -> int:
    """Spin until SIGINT or SIGTERM, then drain and close the bag (the recorder's own loop: the
    events executor blocks in C++, so the signals set a flag that the loop checks every 0.1 s)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    argv = list(sys.argv if args is None else args)
    try:
        opts = parse_args(without_ros_args("recorder", argv))
    except SystemExit as exc:
        return int(exc.code or 0)
    opts.output = opts.output or f"rosbag2_{datetime.now().strftime('%Y_%m_%d-%H_%M_%S')}"
    try:  # before DDS starts and anything subscribes
        check_output_dir(opts.output, "-o", empty=True)
    except RockerBogieError as exc:
        print(f"recorder: error: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    if not init("recorder", argv, signal_handler_options=SignalHandlerOptions.NO):
        return 2
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        node = RecorderNode(opts)
    except STARTUP_ERRORS as exc:
        print(f"recorder: error: {startup_problem(exc)}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = make_executor(opts.executor)
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    finally:
        node.stop()
        executor.remove_node(node)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 1 if node.write_error else 0


if __name__ == "__main__":
    sys.exit(main())
