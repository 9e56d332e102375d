"""Start `python -m scenes.emulate` as a process on free loopback ports: for the tests and the
bench, which then run the session's hardware drivers against it."""
from __future__ import annotations

import dataclasses
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import drivers.cell
from drivers.cell import Cell, dump_cell, load_cell

EMULATED = os.path.join(os.path.dirname(drivers.cell.__file__), "cells", "emulated.toml")


def free_ports(n: int) -> list[int]:
    """n ports free for both TCP and UDP on 127.0.0.1 right now."""
    out, held = [], []
    while len(out) < n:
        t = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        t.bind(("127.0.0.1", 0))
        port = t.getsockname()[1]
        u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            u.bind(("127.0.0.1", port))
        except OSError:
            t.close()
            u.close()
            continue
        held += [t, u]
        out.append(port)
    for s in held:
        s.close()
    return out


def on_free_ports(cell: Cell) -> Cell:
    egm, rws, rdt, http, *cams = free_ports(4 + len(cell.cameras))
    return dataclasses.replace(
        cell, robot=dataclasses.replace(cell.robot, egm_port=egm, rws_url=f"http://127.0.0.1:{rws}"),
        netft=dataclasses.replace(cell.netft, rdt_port=rdt, http_port=http),
        cameras=tuple(dataclasses.replace(c, source=f"tcp://127.0.0.1:{p}") for c, p in zip(cell.cameras, cams)))


def write_cell(cell: Cell, path: str) -> str:
    with open(path, "w") as f:
        f.write(dump_cell(cell))
    return path


class EmulatorProcess:
    """The emulator for the cell file at cell_path with extra CLI args; start() returns once it
    says it is ready. stop() ends it and returns everything it printed."""

    def __init__(self, cell_path: str, args: list[str] = (), ready_timeout_s: float = 120.0):
        self.cell_path, self.args, self.ready_timeout_s = cell_path, list(args), ready_timeout_s
        self.lines: list[str] = []
        self._proc = None

    def start(self) -> EmulatorProcess:
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
        self._proc = subprocess.Popen([sys.executable, "-u", "-m", "scenes.emulate", "--cell", self.cell_path, *self.args],
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=root)
        ready = threading.Event()

        def pump():
            for line in self._proc.stdout:
                self.lines.append(line.rstrip("\n"))
                if line.startswith("emulator ready"):
                    ready.set()
        threading.Thread(target=pump, daemon=True).start()
        t_end = time.monotonic() + self.ready_timeout_s
        while not ready.wait(0.1):
            if self._proc.poll() is not None or time.monotonic() > t_end:
                out = self.stop()
                raise RuntimeError("the emulator did not start:\n" + out)
        return self

    def stop(self) -> str:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.send_signal(signal.SIGTERM)
            try:
                self._proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        time.sleep(0.1)
        return "\n".join(self.lines)

    def __enter__(self):
        return self.start()

    def __exit__(self, *a):
        self.stop()


def emulated_cell_file(directory: str) -> str:
    """emulated.toml moved to free ports, written into directory."""
    return write_cell(on_free_ports(load_cell(EMULATED)), os.path.join(directory, "cell.toml"))
