"""A Ctrl-C that lands in a Python callback run from C code, raised where the C call returns.

python-fcl's broad phase (``manager.collide(other, data, callback)``) calls a Python callback
for every overlapping pair. A KeyboardInterrupt raised in it cannot travel back through the C++
code: Cython prints it ("Exception ignored in: 'fcl.fcl.CollisionCallBack'", with a traceback,
through ``sys.excepthook`` and ``sys.unraisablehook``) and drops it, and the run went on until
the next check. :func:`c_callback_call` runs such a call with both hooks keeping a
KeyboardInterrupt silently, and raises it once the call has returned.
"""

from __future__ import annotations

import sys
import threading

from pr2_assembly.model import work_clock


def c_callback_call(call, *args):
    """``call(*args)`` (an FCL manager's ``collide`` or ``distance`` with a Python callback);
    a KeyboardInterrupt raised in the callback is raised after it, neither printed nor dropped.

    Only on the main thread, where Python delivers signals: other threads (a ROS node's service
    handlers) call straight through and leave the process-wide hooks alone.
    """
    work_clock.tick_geometry(work_clock.BROAD_PHASE_UNITS)  # make_task's limit counts it
    if threading.current_thread() is not threading.main_thread():
        return call(*args)
    caught = []
    excepthook, unraisablehook = sys.excepthook, sys.unraisablehook

    def keep_excepthook(kind, value, traceback):
        if issubclass(kind, KeyboardInterrupt):
            caught.append(value)
        else:
            excepthook(kind, value, traceback)

    def keep_unraisable(unraisable):
        if issubclass(unraisable.exc_type, KeyboardInterrupt):
            caught.append(unraisable.exc_value)
        else:
            unraisablehook(unraisable)

    sys.excepthook, sys.unraisablehook = keep_excepthook, keep_unraisable
    try:
        result = call(*args)
    finally:
        sys.excepthook, sys.unraisablehook = excepthook, unraisablehook
    if caught:
        raise KeyboardInterrupt
    return result
