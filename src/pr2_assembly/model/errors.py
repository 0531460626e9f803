"""One exception family for invalid input and the error codes every response carries.

Expected failures of a planner (no path, unreachable, timeout) are *return values* with an
:class:`ErrorCode`; :class:`AssemblyError` is raised only for input that cannot be used at all.
"""

from __future__ import annotations

from enum import IntEnum


class ErrorCode(IntEnum):
    """Error codes shared by every service response (``int32 error_code``)."""

    SUCCESS = 0
    INVALID_INPUT = 1
    FILE_NOT_FOUND = 2
    INVALID_MESH = 3
    INVALID_POSE = 4
    COLLISION_IN_INPUT = 5
    NO_ORDER = 10
    START_IN_COLLISION = 11
    GOAL_IN_COLLISION = 12
    OUT_OF_BOUNDS = 13
    NO_PATH = 14
    TIMEOUT = 15
    UNREACHABLE = 20
    NO_GRASP = 21
    ARM_COLLISION = 22
    LIMIT_VIOLATION = 23
    EXECUTION_FAILED = 30
    SLIPPED = 31
    OUT_OF_TOLERANCE = 32
    NODE_LOST = 40
    INTERRUPTED = 41
    BUSY = 42  # a node's call queue is full: try again later
    INTERNAL = 99


class AssemblyError(Exception):
    """Invalid input: the message is one line that names the file and/or the field."""

    code: ErrorCode = ErrorCode.INVALID_INPUT

    def __init__(self, message: str, code: ErrorCode | None = None):
        super().__init__(" ".join(str(message).split()))
        if code is not None:
            self.code = code


class TaskFileError(AssemblyError):
    """A task folder, one of its files or one of its fields is unusable."""

    def __init__(self, file: str, field: str | None, problem: str, code: ErrorCode | None = None):
        where = f"{file}: {field}" if field else str(file)
        super().__init__(f"{where}: {problem}", code or ErrorCode.INVALID_INPUT)
        self.file = str(file)
        self.field = field


class RequestError(AssemblyError):
    """A malformed service request or command-line argument."""


class NodeLostError(AssemblyError):
    """A node of the ROS graph died or stopped answering; ``node`` names it (e.g. ``/simulator``)."""

    code = ErrorCode.NODE_LOST

    def __init__(self, node: str, what: str, detail: str):
        super().__init__(f"{what}: node {node} lost ({detail})")
        self.node = node
