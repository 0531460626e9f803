"""The one helper that turns exceptions into service responses (std_srvs/Trigger-style tails).

rospy drops the whole response when a handler raises (the client only sees ServiceException),
so expected failures must become ``success=False`` + ``message`` + ``error_code``. Requests over
the size limits (a string over :data:`MAX_STRING_CHARS`, a list over :data:`MAX_LIST_ITEMS`) are
refused before the handler runs, and a failure message echoed back to the caller is cut to
:data:`MAX_MESSAGE_CHARS`.
"""

from __future__ import annotations

import functools
import logging
import threading
import traceback

from pr2_assembly.model.errors import AssemblyError, ErrorCode, RequestError

log = logging.getLogger(__name__)

MAX_MESSAGE_CHARS = 500  # a failure message: one line, this long at most
MAX_STRING_CHARS = 4096  # any string field of a request (task folders, planner names)
MAX_LIST_ITEMS = 100_000  # any list field of a request (steps, path poses, trajectory points)


def one_line(message: str, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``message`` on one line, cut to ``limit`` characters (saying how long it was)."""
    text = " ".join(str(message).split())
    if len(text) <= limit:
        return text
    tail = f"... ({len(text):,} characters)"
    return text[: limit - len(tail)] + tail


def failure(response_cls, message: str, code: ErrorCode, **fields):
    """A response with success=False, the one-line (truncated) message and the error code."""
    return response_cls(success=False, message=one_line(message), error_code=int(code), **fields)


def check_request_size(message, where: str = "") -> None:
    """Raise :class:`RequestError` naming the first field of ``message`` (a genpy message) over
    :data:`MAX_STRING_CHARS` characters or :data:`MAX_LIST_ITEMS` items (nested messages too)."""
    for name in getattr(message, "__slots__", ()):
        value = getattr(message, name)
        field = f"{where}.{name}" if where else name
        if isinstance(value, (list, tuple)):
            if len(value) > MAX_LIST_ITEMS:
                raise RequestError(f"{field}: {len(value):,} items, more than {MAX_LIST_ITEMS:,}")
            for k, item in enumerate(value):
                _check_value(item, f"{field}[{k}]")
        else:
            _check_value(value, field)


def _check_value(value, field: str) -> None:
    if isinstance(value, (str, bytes)) and len(value) > MAX_STRING_CHARS:
        raise RequestError(f"{field}: {len(value):,} characters, more than {MAX_STRING_CHARS:,}")
    if hasattr(value, "__slots__"):
        check_request_size(value, field)


class CallGate:
    """A node's bound on concurrent calls: ``max_active`` run, ``max_queued`` more wait; any
    call beyond those is answered at once with BUSY (rospy gives every call its own thread, so
    without a bound 100 callers plan at once and hold 100 tasks' worth of memory)."""

    def __init__(self, max_active: int, max_queued: int):
        self.max_active, self.max_queued = max(int(max_active), 1), max(int(max_queued), 0)
        self._running = threading.BoundedSemaphore(self.max_active)
        self._lock = threading.Lock()
        self._admitted = 0

    def admit(self) -> bool:
        """Count a call in, or return False when the node is full."""
        with self._lock:
            if self._admitted >= self.max_active + self.max_queued:
                return False
            self._admitted += 1
            return True

    def run(self, handler, request):
        """Run an admitted call once a slot is free; always counts it out."""
        try:
            with self._running:
                return handler(request)
        finally:
            with self._lock:
                self._admitted -= 1

    def busy_message(self) -> str:
        return (
            f"busy: {self.max_active} call(s) running and {self.max_queued} queued"
            " (~max_active_calls, ~max_queued_calls); try again later"
        )


def service_handler(response_cls, gate: CallGate | None = None):
    """Decorator: a call beyond ``gate`` -> BUSY at once; oversized request or AssemblyError ->
    failure response; any other exception -> INTERNAL failure, logged."""

    def wrap(handler):
        checked = _checked(response_cls, handler)

        @functools.wraps(handler)
        def run(request):
            if gate is None:
                return checked(request)
            if not gate.admit():
                return failure(response_cls, gate.busy_message(), ErrorCode.BUSY)
            return gate.run(checked, request)

        return run

    return wrap


def _checked(response_cls, handler):
    """``handler`` with its request size checked and its exceptions turned into failures."""

    @functools.wraps(handler)
    def run(request):
        try:
            check_request_size(request)
            return handler(request)
        except AssemblyError as exc:
            log.warning("%s: %s", handler.__name__, one_line(str(exc)))
            return failure(response_cls, str(exc), exc.code)
        except Exception as exc:  # a bug: report it, keep serving
            log.error("%s crashed: %s", handler.__name__, traceback.format_exc())
            return failure(response_cls, f"internal error: {type(exc).__name__}: {exc}", ErrorCode.INTERNAL)

    return run
