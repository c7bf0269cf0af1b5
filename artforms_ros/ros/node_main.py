"""The main() of every node, :func:`run_node`: ``rclpy.init`` with rclpy's own SIGINT/SIGTERM
  handlers, a SingleThreadedExecutor spun until the node's ``finished`` future completes (TASK) or forever (PRIM, SERVO), a Ctrl-C that came before rclpy's handler was
  installed honoured right after ``rclpy.init`` (nothing is built or spun; it used to be lost, and
  the node ran on), ``KeyboardInterrupt``/``ExternalShutdownException`` as a normal stop
  (and so any error raised inside rclpy once a signal has shut the context down: the Ctrl-C
  race never exits non-zero), ``-h``/``--help`` prints the node's parameters and starts nothing, a clear
  FATAL line and exit code 2 for a configuration error, and in ``finally``: the node's
  ``on_shutdown()`` (save state), ``destroy_node()``, ``rclpy.try_shutdown()``. A crash in
  native code (SIGSEGV, SIGABRT, ...) writes every thread's Python stack to stderr first
  (``faulthandler``), so the node's log names the call it died in.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from artforms_ros.core.errors import ArtformsError, ConfigError

__all__ = ["run_node", "node_help", "in_main_thread", "warming_up", "EXIT_CONFIG"]

EXIT_CONFIG = 2
#: s: once the node's own shutdown (saving, closing bags) is done, the DDS teardown that follows
#: (destroy_node, rclpy shutdown) gets this long; Fast DDS can deadlock in it (a receive thread
#: holding the participant's lock), and then the process exits without waiting for it
TEARDOWN_TIMEOUT_S = 10.0


def in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _wants_help(argv: Sequence[str]) -> bool:
    """-h / --help before any --ros-args section."""
    for a in argv[1:]:
        if a == "--ros-args":
            return False
        if a in ("-h", "--help"):
            return True
    return False


def node_help(name: str) -> str:
    """Usage of a node executable: how to pass parameters and its own parameter table."""
    from artforms_ros.core.params import describe_line
    from artforms_ros.ros.ros_params import own_parameters

    specs = own_parameters(name)
    configured = any(p.name == "config_file" for p in specs)
    lines = [f"usage: {name} [--ros-args -p NAME:=VALUE ... | --params-file FILE]", "",
             f"{name}'s own parameters" + (" (and every configuration parameter: `artforms params`):" if configured
                                           else ":")]
    lines += ["  " + describe_line(p) for p in specs]
    return "\n".join(lines)


def ros_args_error(e: BaseException) -> str:
    """rcl's complaint about a node's --ros-args, without the C source location it appends (by
    the exception's name: its class lives in rclpy's private extension module)."""
    if type(e).__name__ == "UnknownROSArgsError":
        return f"unknown ROS argument(s) {e}"
    text = str(e).removeprefix("failed to initialize rcl: ")
    return text.split(", at /")[0].strip()


def _init_without_rcl_parse_errors(rclpy, argv: list[str], crash_stacks_on_fd2: bool) -> None:
    """``rclpy.init(args=argv)`` with what it writes to stderr held until it returns: rcl logs its
    own ``[ERROR] ... [rcl]: Failed to parse ...`` line before it raises on a bad ``--ros-args``,
    and the raise becomes our one FATAL line, so that line is dropped; everything else it wrote
    is written after, as it came. ``crash_stacks_on_fd2``: faulthandler writes to fd 2 (run_node
    turned it on): for the while it is pointed at the real stderr, so a crash in native code
    meanwhile still leaves its stack in the log."""
    import faulthandler
    import tempfile

    sys.stderr.flush()
    saved = os.dup(2)
    held = tempfile.TemporaryFile()
    failed = False
    crash_stacks = crash_stacks_on_fd2 and faulthandler.is_enabled()
    try:
        if crash_stacks:
            faulthandler.enable(file=saved, all_threads=True)
        os.dup2(held.fileno(), 2)
        try:
            rclpy.init(args=argv)
        except Exception:
            failed = True
            raise
    finally:
        os.dup2(saved, 2)
        if crash_stacks:
            faulthandler.enable(file=sys.stderr, all_threads=True)
        os.close(saved)
        held.seek(0)
        text = held.read().decode("utf-8", "replace")
        held.close()
        if failed:
            text = "".join(ln for ln in text.splitlines(keepends=True) if "[rcl]: Failed to parse" not in ln)
        if text:
            sys.stderr.write(text)
            sys.stderr.flush()


#: a directory in this variable: every node process profiles its spin (cProfile) and writes
#: ``<dir>/<node>_<pid>.pstats`` when it ends (``artforms bench --profile`` sets it); the node's
#: construction is inside the profile (``__init__`` in its cumulative column)
PROFILE_ENV = "ARTFORMS_PROFILE"


def _start_profile():
    """A running cProfile.Profile when PROFILE_ENV names a directory, else None."""
    if not os.environ.get(PROFILE_ENV):
        return None
    import cProfile

    prof = cProfile.Profile()
    prof.enable()
    return prof


def _dump_profile(prof, name: str) -> None:
    if prof is None:
        return
    prof.disable()
    d = Path(os.environ[PROFILE_ENV])
    try:
        d.mkdir(parents=True, exist_ok=True)
        prof.dump_stats(str(d / f"{name.strip('/').replace('/', '_')}_{os.getpid()}.pstats"))
    except OSError as e:
        print(f"[{name}] note: the profile could not be written to {d}: {e}", file=sys.stderr, flush=True)


def run_node(make: Callable[[], Any], args: list[str] | None = None, name: str = "node") -> int:
    """main() of a node: see the module docstring. ``make()`` builds the node (after init); a
    node with a ``finished`` Future ends the process when it completes (``exit_code`` is the
    process's exit code), and may define
    ``on_shutdown()`` (called in finally, before destroy_node, also after SIGINT/SIGTERM)."""
    import signal

    argv = list(args if args is not None else sys.argv)
    if _wants_help(argv):
        print(node_help(name))
        return 0
    # SIGINT: only recorded here; rclpy's own handler (chained in front of this one) shuts the
    # context down and the executor ends with ExternalShutdownException. Python's default
    # handler would also raise KeyboardInterrupt at a random point inside rclpy, where pybind
    # turns it into a RuntimeError: the exit code then depended on timing.
    # Until rclpy.init has installed rclpy's handler, a SIGINT reaches only this one: it must be
    # honoured after init (else the node starts and spins until killed).
    stopped: list[int] = []
    if in_main_thread():
        signal.signal(signal.SIGINT, lambda signum, frame: stopped.append(signum))

    import faulthandler

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from artforms_ros.ros.dds import apply_fastdds_env

    # a crash inside rclpy or the middleware (SIGSEGV, SIGABRT, SIGBUS, SIGFPE, SIGILL) writes every
    # thread's Python stack to stderr (the node's log under `artforms run`) before the process dies:
    # the log then says which call it was in
    own_faulthandler = not faulthandler.is_enabled()   # (under pytest it is on already, on a file of its own)
    if own_faulthandler:
        faulthandler.enable(all_threads=True)
    if in_main_thread():
        # a stop that hangs can be looked at: SIGUSR1 writes every thread's Python stack to stderr
        faulthandler.register(signal.SIGUSR1, all_threads=True, chain=False)

    def stop_requested() -> bool:
        # a Python call: a Python-level handler still pending runs before this returns
        return bool(stopped)

    apply_fastdds_env()   # one machine unless the environment says otherwise (dds.py)
    try:
        _init_without_rcl_parse_errors(rclpy, argv, own_faulthandler)
    except Exception as e:   # rcl's argument parser: one line that says what, not a traceback
        print(f"[FATAL] {name}: the command line's ROS arguments are not valid: {ros_args_error(e)} "
              f"(`--ros-args -p name:=value -r from:=to --params-file FILE`; `{name} --help` lists the parameters)",
              file=sys.stderr, flush=True)
        return EXIT_CONFIG
    node = None
    executor = None
    prof = None
    rc = 0
    try:
        # the executor first: built on a context that a Ctrl-C has just shut down, rclpy's
        # Executor fails half-way and prints a traceback from its __del__
        executor = SingleThreadedExecutor()
        if stop_requested():        # Ctrl-C before rclpy's handler existed: build nothing
            return 0
        prof = _start_profile()     # the node's construction too: its share is small, shown apart
        node = make()
        executor.add_node(node)
        finished = getattr(node, "finished", None)
        if not stop_requested():    # (a Ctrl-C while the node was built: rclpy shut the context down)
            if finished is None:
                executor.spin()
            else:
                # no timeout: a timeout makes rclpy create a timer on every spin_once (slow)
                executor.spin_until_future_complete(finished)
            rc = int(getattr(node, "exit_code", 0) or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        rc = 0
    except ConfigError as e:
        print(f"[{name}] FATAL: invalid configuration: {e}", file=sys.stderr, flush=True)
        rc = EXIT_CONFIG
    except ArtformsError as e:
        print(f"[{name}] FATAL: {e}", file=sys.stderr, flush=True)
        rc = 1
    except Exception:
        if rclpy.ok() and not stopped:
            raise
        # Ctrl-C / SIGTERM landed inside rclpy (a take or publish on a context being shut down
        # raises RCLError / RuntimeError): that is the requested stop, not a failure
        rc = 0
    finally:
        _dump_profile(prof, name)
        if node is not None:
            try:
                hook = getattr(node, "on_shutdown", None)
                if hook is not None:
                    hook()
            except Exception as e:  # never lose the destroy/shutdown below
                print(f"[{name}] error during shutdown: {e!r}", file=sys.stderr, flush=True)
                rc = rc or 1
            watchdog = _teardown_watchdog(name, rc)
            try:
                if executor is not None:
                    executor.shutdown(timeout_sec=1.0)
                node.destroy_node()
            except Exception as e:  # the same shutdown race, on the way out
                if rclpy.ok() and not stopped:
                    raise
                print(f"[{name}] note: {type(e).__name__} while destroying the node after shutdown", file=sys.stderr,
                      flush=True)
        elif executor is not None:   # stopped before the node existed
            executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
        if node is not None:
            watchdog.cancel()
    return rc


class warming_up:
    """``with warming_up(logger, "PRIM"):`` around a node's warm-up (its numba kernels
    loaded before it publishes anything): when it takes longer than ``after`` s -- a first start
    after an install or an edit compiles them -- one INFO line says so while it runs, and one
    when it is over with the time it took; a warm start says nothing."""

    def __init__(self, logger: Any, what: str, after: float = 2.0):
        self.logger, self.what, self.after = logger, what, float(after)
        self.announced = False
        self._timer = threading.Timer(self.after, self._announce)
        self._timer.daemon = True

    def _announce(self) -> None:
        self.announced = True
        self.logger.info(f"compiling {self.what}'s kernels (a first start after an install or an edit; cached "
                         "for the next start): this takes up to a minute")

    def __enter__(self) -> "warming_up":
        self.t0 = time.monotonic()
        self._timer.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._timer.cancel()
        self.took = time.monotonic() - self.t0
        if self.announced and exc[0] is None:
            self.logger.info(f"{self.what}'s kernels ready after {self.took:.1f} s")


def _teardown_watchdog(name: str, rc: int) -> threading.Timer:
    """A started daemon timer that ends the process with ``rc`` if the DDS teardown after the node's
    own shutdown has not returned within TEARDOWN_TIMEOUT_S (everything it keeps is saved by then)."""
    def expire() -> None:
        print(f"[{name}] note: the DDS teardown did not return within {TEARDOWN_TIMEOUT_S:g} s after the node "
              f"had saved everything; exiting without it", file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(rc)

    t = threading.Timer(TEARDOWN_TIMEOUT_S, expire)
    t.daemon = True
    t.start()
    return t
