"""The kernel of ``derive notebook --execute``, started before anything else the command does.

Through nbclient, the kernel process began only after the command had loaded SymPy, built the notebook and
imported Jupyter's client (zmq, tornado, a kernel spec looked up: ~0.5 s), and the notebook's first cell then
imported SymPy, matplotlib and derive again in the kernel. Here the process is started with the standard
library alone, first, and loads those modules (:data:`PRELOAD`) while the command does its own work on the
other core: the cells find them loaded. It is ipykernel on this Python (``python -m ipykernel_launcher``: what
Jupyter's ``python3`` kernel runs, and a kernel that imports the derive that wrote the notebook), without its
debugger; its sockets are Unix sockets in a private folder (no TCP port open to other users of the machine,
no "running over TCP without encryption" warning), its working folder an empty one of its own (see
:func:`~derive.outputs.notebook.execute`).

:class:`Kernel` also stands for the kernel manager nbclient asks whether the kernel lives and to stop it; it
is stopped with SIGKILL to its process group once the cells have run (the notebook is complete by then: an
orderly shutdown only waits for the interpreter to free SymPy's objects, and for jupyter_client's 0.1 s polls).
"""
from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["Kernel", "PRELOAD"]

#: what the notebook's cells import, loaded by the kernel as it starts (module names: nothing is bound in the
#: notebook's namespace; a module that fails to load is simply loaded, and fails, in its cell)
PRELOAD = ("matplotlib.pyplot", "IPython.display", "derive.outputs.cells", "derive.outputs.figures",
           "derive.core.solution", "derive.core.derivation")

#: ``python -m ipykernel_launcher`` without the debugger: ipykernel loads debugpy (a sixth of a second of the
#: kernel's start) whenever it can, and nobody attaches a debugger to a batch run
_LAUNCH = ("import runpy, sys; sys.modules['debugpy'] = None; "
           "runpy.run_module('ipykernel_launcher', run_name='__main__', alter_sys=True)")

#: a Unix socket's path must fit in sockaddr_un (108 bytes on Linux, 104 on macOS)
_UNIX_PATH = 100


class Kernel:
    """An ipykernel process, started on construction; :meth:`close` ends it (and anything it started) and
    removes its folder."""

    kernel_id = "derive"
    ipykernel = True

    def __init__(self, env: dict | None = None):
        self.root = Path(tempfile.mkdtemp(prefix="derive-kernel-"))  # 0700: the key and the sockets are ours
        self.process = None
        try:
            self.cwd = self.root / "cwd"
            self.cwd.mkdir()
            self.connection_file = self.root / "kernel.json"
            info = {"key": secrets.token_hex(32), "signature_scheme": "hmac-sha256", "kernel_name": "python3",
                    "shell_port": 1, "iopub_port": 2, "stdin_port": 3, "control_port": 4, "hb_port": 5}
            if len(str(self.root / "k-5")) <= _UNIX_PATH and hasattr(socket, "AF_UNIX"):
                info.update(transport="ipc", ip=str(self.root / "k"))
            else:  # a long TMPDIR (or no Unix sockets): the loopback interface, on free ports
                info.update(transport="tcp", ip="127.0.0.1", **dict(zip(
                    ("shell_port", "iopub_port", "stdin_port", "control_port", "hb_port"), _free_ports(5))))
            fd = os.open(self.connection_file, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(info, fh)
            self.info = info
            preload = "; ".join(f"__import__({m!r})" for m in PRELOAD)
            env = dict(os.environ if env is None else env)
            env["JPY_PARENT_PID"] = str(os.getpid())  # the kernel ends itself should this process die
            # as jupyter_client launches a kernel: its own session (a stop or an interrupt reaches its whole
            # group), stdin closed; its log (and tracebacks of a stop) discarded
            self.process = subprocess.Popen(
                [sys.executable, "-c", _LAUNCH, "-f", str(self.connection_file),
                 "--HistoryManager.enabled=False", f"--IPKernelApp.exec_lines={preload}"],
                stdin=subprocess.PIPE, stderr=subprocess.DEVNULL, cwd=self.cwd, env=env, start_new_session=True)
            self.process.stdin.close()
        except BaseException:  # a stop (or a failure) just after the start: no kernel left behind
            if self.process is not None:
                self._signal(signal.SIGKILL)
                self.process.wait()
            shutil.rmtree(self.root, ignore_errors=True)
            raise
        self.closed = False

    # -- what nbclient asks of a kernel manager --------------------------------------------------------------

    @property
    def has_kernel(self) -> bool:
        return not self.closed

    def alive(self) -> bool:
        return not self.closed and self.process.poll() is None

    async def is_alive(self) -> bool:
        return self.alive()

    async def interrupt_kernel(self) -> None:
        self._signal(signal.SIGINT)

    async def shutdown_kernel(self, now: bool = False, restart: bool = False) -> None:
        self.close()

    async def cleanup_resources(self, restart: bool = False) -> None:
        pass  # the folder goes with close()

    def client(self):
        """A jupyter_client AsyncKernelClient of this kernel (its channels not started)."""
        from jupyter_client.asynchronous import AsyncKernelClient

        kc = AsyncKernelClient(connection_file=str(self.connection_file))
        kc.load_connection_file()
        kc.is_alive = self.is_alive  # the process, not a heartbeat
        return kc

    # -------------------------------------------------------------------------------------------------------

    def _signal(self, sig: int) -> None:
        try:
            os.killpg(self.process.pid, sig)  # its own session: the group of its pid
        except (ProcessLookupError, PermissionError):
            pass

    def close(self) -> None:
        """End the kernel and every process of its group, wait for it, remove its folder (again: nothing)."""
        if self.closed:
            return
        self.closed = True
        self._signal(signal.SIGKILL)
        self.process.wait()
        shutil.rmtree(self.root, ignore_errors=True)


def _free_ports(n: int) -> list[int]:
    """``n`` ports free on the loopback interface now (the kernel binds them a moment later)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()
