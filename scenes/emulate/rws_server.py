"""The RWS endpoints (RobotWare 6 REST, JSON with `?json=1`) that drivers/irb120/rws.py uses,
served from an EmulatedController's RAPID state."""
from __future__ import annotations

import json
import threading
import urllib.parse
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from scenes.emulate.controller import EmulatedController

COMMAND_PATH = "/rw/rapid/symbol/data/RAPID/{task}/fgtip_cmd"


def _state(*items) -> bytes:
    return json.dumps({"_embedded": {"_state": list(items)}}).encode()


def _error(msg: str) -> bytes:
    return json.dumps({"_embedded": {"status": {"code": -1073445865, "msg": msg}}}).encode()


class RwsServer:
    def __init__(self, controller: EmulatedController, host: str = "127.0.0.1", port: int = 0, task: str = "T_ROB1"):
        ctl = controller

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *a):  # quiet: the emulator prints what matters
                pass

            def _reply(self, code: int, body: bytes = b""):
                self.send_response(code)
                if body:
                    self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def do_GET(self):
                path = urllib.parse.urlsplit(self.path).path.rstrip("/")
                st = ctl.state
                if path == "/rw/panel/ctrlstate":
                    return self._reply(200, _state({"ctrlstate": st.ctrlstate}))
                if path == "/rw/panel/opmode":
                    return self._reply(200, _state({"opmode": st.opmode}))
                if path == "/rw/rapid/execution":
                    return self._reply(200, _state({"ctrlexecstate": "running" if st.running else "stopped", "cycle": "once"}))
                if path == "/rw/rapid/tasks":
                    return self._reply(200, _state({"name": task, "type": "normal", "taskstate": "linked", "excstate":
                                                    "started" if st.running else "ready", "active": "On", "motiontask": "TRUE"}))
                if path == COMMAND_PATH.format(task=task):
                    return self._reply(200, _state({"value": json.dumps(st.command)}))
                self._reply(404, _error(f"no resource {path}"))

            def do_POST(self):
                u = urllib.parse.urlsplit(self.path)
                path, query = u.path.rstrip("/"), urllib.parse.parse_qs(u.query)
                n = int(self.headers.get("Content-Length") or 0)
                form = urllib.parse.parse_qs(self.rfile.read(n).decode(errors="replace")) if n else {}
                action = (query.get("action") or [""])[0]
                if path == "/rw/rapid/execution":
                    if action == "start":
                        why = ctl.start()
                        return self._reply(400, _error(why)) if why else self._reply(204)
                    if action == "stop":
                        ctl.stop()
                        return self._reply(204)
                    if action == "resetpp":
                        return self._reply(400, _error("the program is running")) if ctl.state.running else self._reply(204)
                if path == f"/rw/rapid/tasks/{task}" and action in ("activate", "deactivate"):
                    return self._reply(204)
                if path == COMMAND_PATH.format(task=task) and action == "set":
                    value = (form.get("value") or [""])[0]
                    if not (len(value) >= 2 and value[0] == value[-1] == '"'):
                        return self._reply(400, _error(f"fgtip_cmd is a string: {value!r}"))
                    with ctl.lock:
                        ctl.state.command = value[1:-1]
                    return self._reply(204)
                self._reply(404, _error(f"no resource {path} action {action}"))

        self._httpd = ThreadingHTTPServer((host, port), Handler)
        self._httpd.daemon_threads = True
        self.port = self._httpd.server_address[1]
        self._thread = threading.Thread(target=self._httpd.serve_forever, name="rws", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._httpd.shutdown()
        self._httpd.server_close()
