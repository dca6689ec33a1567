"""Open an HTML page in headless Chromium (Debian's ``chromium``) and report console errors and images
that do not decode.  The DevTools protocol runs over ``--remote-debugging-pipe`` (file descriptors
3 and 4, NUL-separated JSON): no port is opened and no extra Python package is needed.

``make test`` installs the browser (``apt-get install -y chromium``, skipped when present)."""
from __future__ import annotations

import json
import os
import select
import shutil
import subprocess
import tempfile
import time

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-extensions",
         "--disable-default-apps", "--mute-audio", "--remote-debugging-pipe"]

CHECK_IMAGES = """(async () => {
  const out = [];
  for (const img of Array.from(document.images)) {
    let ok = true, why = "";
    try { await img.decode(); } catch (e) { ok = false; why = String(e); }
    out.push({src: img.getAttribute("src"), ok: ok && img.naturalWidth > 0, w: img.naturalWidth,
              h: img.naturalHeight, why: why});
  }
  return JSON.stringify({title: document.title, images: out});
})()"""


def chromium_path() -> str | None:
    for name in ("chromium", "chromium-browser"):
        p = shutil.which(name)
        if p:
            return p
    return None


class PageCheck:
    def __init__(self, title, images, console_errors, exceptions, log_errors):
        self.title, self.images = title, images
        self.console_errors, self.exceptions, self.log_errors = console_errors, exceptions, log_errors

    @property
    def errors(self) -> list[str]:
        return self.console_errors + self.exceptions + self.log_errors

    @property
    def bad_images(self) -> list[dict]:
        return [i for i in self.images if not i["ok"]]


def _to_3_4(r, w):
    """In the child: the command pipe's read end on fd 3, the answer pipe's write end on fd 4."""
    r2, w2 = os.dup(r), os.dup(w)          # out of the way of 3 and 4 first
    os.dup2(r2, 3)
    os.dup2(w2, 4)
    os.set_inheritable(3, True)
    os.set_inheritable(4, True)


class _Pipe:
    def __init__(self, exe: str, profile: str):
        r_in, w_in = os.pipe()      # we write commands -> browser fd 3
        r_out, w_out = os.pipe()    # browser fd 4 -> we read
        self.proc = subprocess.Popen(
            [exe, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(3, 4), preexec_fn=lambda: _to_3_4(r_in, w_out),
            start_new_session=True)
        os.close(r_in)
        os.close(w_out)
        self.w, self.r = w_in, r_out
        self.buf = b""
        self.next_id = 0
        self.events: list[dict] = []

    def send(self, method, params=None, session=None, timeout=60.0):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.w, json.dumps(msg).encode() + b"\0")
        want = self.next_id
        t_end = time.monotonic() + timeout
        while True:
            reply = None
            # keep every other message of the batch, also those after the reply (under load the
            # reply and the page's next events come in one read: dropping the rest lost the
            # broken control page's console error in CI, before and after the console barrier)
            for m in self._read(t_end):
                if m.get("id") == want and reply is None:
                    reply = m
                else:
                    self.events.append(m)
            if reply is not None:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def wait_event(self, method, session=None, timeout=60.0):
        t_end = time.monotonic() + timeout
        while True:
            for k, m in enumerate(self.events):
                if m.get("method") == method and (session is None or m.get("sessionId") == session):
                    return self.events.pop(k)
            for m in self._read(t_end):
                self.events.append(m)

    def _read(self, t_end):
        while b"\0" not in self.buf:
            left = t_end - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from chromium")
            rl, _, _ = select.select([self.r], [], [], left)
            if rl:
                chunk = os.read(self.r, 1 << 20)
                if not chunk:
                    raise RuntimeError(f"chromium closed the pipe (exit {self.proc.poll()})")
                self.buf += chunk
        out = []
        while b"\0" in self.buf:
            raw, _, self.buf = self.buf.partition(b"\0")
            out.append(json.loads(raw))
        return out

    def close(self):
        try:
            self.send("Browser.close", timeout=10)
        except Exception:  # noqa: BLE001
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, 9)
            self.proc.wait()
        os.close(self.w)
        os.close(self.r)


def check_pages(paths: list[str], timeout: float = 60.0) -> list[PageCheck]:
    """Load each HTML file in its own tab of one fresh headless Chromium profile; collect what went wrong."""
    exe = chromium_path()
    if exe is None:
        raise FileNotFoundError("chromium not installed (make test installs it: apt-get install -y chromium)")
    profile = tempfile.mkdtemp(prefix="tow-chromium-")
    b = _Pipe(exe, profile)
    try:
        return [_check(b, p, timeout) for p in paths]
    finally:
        b.close()
        shutil.rmtree(profile, ignore_errors=True)


def check_page(path: str, timeout: float = 60.0) -> PageCheck:
    return check_pages([path], timeout)[0]


#: logged by the page after the checks: the barrier for its console events
SENTINEL = "__tow_sil_console_barrier__"


def _check(b: _Pipe, path: str, timeout: float) -> PageCheck:
    tid = b.send("Target.createTarget", {"url": "about:blank"})["targetId"]
    sid = b.send("Target.attachToTarget", {"targetId": tid, "flatten": True})["sessionId"]
    for dom in ("Page", "Runtime", "Log"):
        b.send(f"{dom}.enable", session=sid)
    b.send("Page.navigate", {"url": "file://" + os.path.abspath(path)}, session=sid)
    # the load event; if it does not come (seen once in CI with the other xdist worker busy), the
    # document's own readyState decides, so a lost event is told from a page that never loads
    t0 = time.monotonic()
    while True:
        try:
            b.wait_event("Page.loadEventFired", session=sid, timeout=min(10.0, timeout))
            break
        except TimeoutError as exc:
            st = b.send("Runtime.evaluate", {"expression": "document.readyState + ' ' + location.href",
                                             "returnByValue": True}, session=sid, timeout=timeout)
            state = str(st.get("result", {}).get("value", ""))
            if state.startswith("complete file://"):
                break
            if time.monotonic() - t0 > timeout:
                seen = sorted({m.get("method", "") for m in b.events if m.get("sessionId") == sid})
                raise TimeoutError(f"{path}: not loaded in {timeout} s (readyState {state!r}; "
                                   f"events seen: {seen})") from exc
    res = b.send("Runtime.evaluate", {"expression": CHECK_IMAGES, "awaitPromise": True, "returnByValue": True},
                 session=sid, timeout=timeout)
    page = json.loads(res["result"]["value"])
    # late messages: the renderer's console events and the browser's page events travel apart, so
    # under load a console error can arrive after the load event.  A barrier, not a time window
    # (a 1 s window lost the control page's console error in CI with a busy process beside it):
    # the page logs a sentinel now, and the renderer delivers its console events in order, so once
    # the sentinel is here every earlier console message is too; then 0.5 s more for the browser's
    # own Log entries (failed loads), which travel apart
    b.send("Runtime.evaluate", {"expression": f"console.debug({SENTINEL!r})"}, session=sid, timeout=timeout)
    t_end = time.monotonic() + timeout

    def sentinel_seen():
        return any(m.get("sessionId") == sid and m.get("method") == "Runtime.consoleAPICalled"
                   and any(a.get("value") == SENTINEL for a in m["params"].get("args", []))
                   for m in b.events)
    while not sentinel_seen():
        b.events.extend(b._read(t_end))         # TimeoutError after ``timeout``: said so
    t_late = time.monotonic() + 0.5
    while True:
        try:
            b.events.extend(b._read(t_late))
        except TimeoutError:
            break
    ev = [m for m in b.events if m.get("sessionId") == sid]
    b.events = [m for m in b.events if m.get("sessionId") != sid]
    console = [" ".join(str(a.get("value", a.get("description", ""))) for a in m["params"]["args"])
               for m in ev if m.get("method") == "Runtime.consoleAPICalled"
               and m["params"]["type"] in ("error", "assert")]
    exc = [m["params"]["exceptionDetails"].get("text", "exception") + " " +
           str(m["params"]["exceptionDetails"].get("exception", {}).get("description", ""))
           for m in ev if m.get("method") == "Runtime.exceptionThrown"]
    logs = [f"{m['params']['entry'].get('source')}: {m['params']['entry'].get('text')} "
            f"{m['params']['entry'].get('url', '')}"
            for m in ev if m.get("method") == "Log.entryAdded" and m["params"]["entry"]["level"] == "error"]
    b.send("Target.closeTarget", {"targetId": tid})
    return PageCheck(page["title"], page["images"], console, exc, logs)
