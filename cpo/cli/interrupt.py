"""Ctrl-C during a command: the clean stop, and the exit a solver's C code cannot hold up."""

from __future__ import annotations

import sys

INTERRUPT_GRACE_S = 3.0


def stop_on_ctrl_c():
    """Ctrl-C raises KeyboardInterrupt as usual (the command stops, prints `interrupted`
    and exits 130). A watcher thread also hears the signal (through the wakeup file
    descriptor that Python's C-level handler writes to, so even while the main thread is
    inside a solver's C code, where no Python handler can run); if the process is still
    alive INTERRUPT_GRACE_S later (HiGHS ignores its interrupt flag in some phases, an LP
    solve holds the main thread), it prints `interrupted` and exits 130 at once. Every file
    cpo writes goes to a temporary name first and is then renamed, so nothing half-written
    is left. Returns a function that undoes this."""
    import signal
    import socket
    import threading

    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return lambda: None  # ignored (a background job) or handled by an embedding program
    r, w = socket.socketpair()
    w.setblocking(False)
    try:
        previous = signal.set_wakeup_fd(w.fileno(), warn_on_full_buffer=False)
    except ValueError:
        r.close()
        w.close()
        return lambda: None

    done = threading.Event()

    def watch() -> None:
        import os

        while True:
            try:
                data = r.recv(64)
            except OSError:
                return
            if not data:
                return
            if signal.SIGINT in data:
                if done.wait(INTERRUPT_GRACE_S):
                    return  # the command stopped by itself
                print("interrupted", file=sys.stderr, flush=True)
                os._exit(130)

    threading.Thread(target=watch, name="cpo-ctrl-c", daemon=True).start()

    def restore() -> None:
        done.set()
        signal.set_wakeup_fd(previous)
        w.close()
        r.close()

    return restore
