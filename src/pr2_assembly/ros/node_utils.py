"""Small pieces every node shares: logging bridged to rosout, ~param reading, a task cache."""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections import OrderedDict
from pathlib import Path

import rospy

from pr2_assembly.model import Task, load_task, resolve_task_folder


class RosoutHandler(logging.Handler):
    """Forward library ``logging`` records to rospy (and so to /rosout)."""

    def emit(self, record: logging.LogRecord) -> None:
        message = self.format(record)
        if record.levelno >= logging.ERROR:
            rospy.logerr(message)
        elif record.levelno >= logging.WARNING:
            rospy.logwarn(message)
        elif record.levelno >= logging.INFO:
            rospy.loginfo(message)
        else:
            rospy.logdebug(message)


def bridge_logging(level: int = logging.INFO) -> None:
    """Send the ``pr2_assembly`` library loggers to rosout."""
    logger = logging.getLogger("pr2_assembly")
    logger.setLevel(level)
    if not any(isinstance(h, RosoutHandler) for h in logger.handlers):
        handler = RosoutHandler()
        handler.setFormatter(logging.Formatter("%(name)s: %(message)s"))
        logger.addHandler(handler)
    logger.propagate = False


def param(name: str, default):
    """A private ``~name`` parameter, cast to the default's type."""
    value = rospy.get_param(f"~{name}", default)
    return type(default)(value) if default is not None else value


def settings_from_params(settings_cls):
    """A settings dataclass filled from the node's ``~<field>`` parameters (defaults otherwise)."""
    return settings_cls(**{f.name: param(f.name, f.default) for f in dataclasses.fields(settings_cls)})


def spin_node(name: str, make_node, settings_cls, service: str) -> int:
    """init_node, logging bridge, build the node from its ~params, log what it serves, spin."""
    rospy.init_node(name)
    bridge_logging()
    make_node(settings_from_params(settings_cls))
    rospy.loginfo("%s: serving %s", name, rospy.resolve_name(service))
    rospy.spin()
    return 0


class TaskCache:
    """Loaded task folders, reloaded when task.yaml changes (meshes are slow to parse); the
    ``size`` most recently used are kept, so a node asked for task after task stays bounded."""

    def __init__(self, size: int = 8):
        self._tasks: OrderedDict[Path, tuple[float, Task]] = OrderedDict()
        self._size = size
        self._lock = threading.Lock()  # calls run in their own threads

    def load(self, spec: str) -> Task:
        """The task in folder ``spec`` (raises TaskFileError for a bad folder)."""
        folder = resolve_task_folder(spec).resolve()
        stamp = max((p.stat().st_mtime for p in folder.glob("*") if p.is_file()), default=0.0)
        with self._lock:
            cached = self._tasks.get(folder)
        if cached is None or cached[0] != stamp:
            cached = (stamp, load_task(folder))
        with self._lock:
            self._tasks[folder] = cached
            self._tasks.move_to_end(folder)
            while len(self._tasks) > self._size:
                self._tasks.popitem(last=False)
        return cached[1]
