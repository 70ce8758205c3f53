#!/usr/bin/python3
"""Opens a Cinema database's viewer (index.html) in headless Chromium from
file://, drives it as a user would (drag, arrow keys, the time slider) and
checks after every action that the image shown is the file data.csv names
for the parameters shown, loaded at the PNG's own size, with no console
error or failed load.

    viewer_browser_test.py CHROMIUM DB [--screenshot PNG] [--expect-time]

Chromium is driven over the DevTools protocol on --remote-debugging-pipe
(file descriptors 3 and 4, messages ending in NUL): no network, no other
package.
"""
import argparse
import csv
import fcntl
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time


class Browser:
    def __init__(self, chromium):
        self.profile = tempfile.mkdtemp(prefix="cinesched-viewer-")
        to_child_r, self.to_child = os.pipe()
        self.from_child, from_child_w = os.pipe()
        # The child reads commands on fd 3 and writes replies on fd 4: its
        # ends go above both first, so that neither dup2 overwrites the other.
        child_r = fcntl.fcntl(to_child_r, fcntl.F_DUPFD, 10)
        child_w = fcntl.fcntl(from_child_w, fcntl.F_DUPFD, 10)
        os.close(to_child_r)
        os.close(from_child_w)

        def pipes_at_3_and_4():
            os.dup2(child_r, 3)
            os.dup2(child_w, 4)

        self.proc = subprocess.Popen(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu",
             "--disable-background-networking", "--no-first-run", "--no-default-browser-check",
             "--disable-extensions", "--user-data-dir=" + self.profile,
             "--remote-debugging-pipe", "--window-size=900,700", "about:blank"],
            pass_fds=(3, 4), preexec_fn=pipes_at_3_and_4,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(child_r)
        os.close(child_w)
        self.next_id = 0
        self.buffer = b""
        self.events = []
        self.session = None

    def close(self):
        try:
            self.send("Browser.close", session=False)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)

    def _read_message(self, deadline):
        while b"\0" not in self.buffer:
            if time.time() > deadline:
                raise TimeoutError("no reply from chromium")
            chunk = os.read(self.from_child, 1 << 16)
            if not chunk:
                raise RuntimeError("chromium closed the pipe (exit %s)" % self.proc.poll())
            self.buffer += chunk
        message, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(message)

    def send(self, method, params=None, session=True, timeout=30):
        self.next_id += 1
        message = {"id": self.next_id, "method": method, "params": params or {}}
        if session and self.session:
            message["sessionId"] = self.session
        os.write(self.to_child, json.dumps(message).encode() + b"\0")
        deadline = time.time() + timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError("%s: %s" % (method, reply["error"]))
                return reply.get("result", {})
            self.events.append(reply)

    def pump(self, seconds):
        """Collects the events that arrive within `seconds`."""
        self.send("Runtime.evaluate", {"expression": "1"}, timeout=seconds + 30)

    def evaluate(self, expression):
        result = self.send("Runtime.evaluate",
                           {"expression": expression, "returnByValue": True, "awaitPromise": True})
        if "exceptionDetails" in result:
            raise RuntimeError("page script failed: %s" % result["exceptionDetails"])
        return result["result"].get("value")

    def problems(self):
        """Console errors, uncaught exceptions and failed loads seen so far."""
        found = []
        for e in self.events:
            method, params = e.get("method"), e.get("params", {})
            if method == "Runtime.exceptionThrown":
                found.append("exception: %s" % params["exceptionDetails"].get("text"))
            elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
                found.append("console.%s: %s" % (params["type"], params.get("args")))
            elif method == "Log.entryAdded" and params["entry"].get("level") == "error":
                found.append("log: %s" % params["entry"].get("text"))
            elif method == "Network.loadingFailed":
                found.append("load failed: %s" % params.get("errorText"))
        return found


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n":
        raise AssertionError("%s is not a PNG" % path)
    return struct.unpack(">II", head[16:24])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("chromium")
    parser.add_argument("db")
    parser.add_argument("--screenshot")
    parser.add_argument("--expect-time", action="store_true",
                        help="the database has a time column: drive its slider")
    args = parser.parse_args()
    db = os.path.abspath(args.db)
    with open(os.path.join(db, "data.csv"), newline="") as f:
        table = list(csv.reader(f))
    header, rows = table[0], table[1:]
    file_column = next(i for i, c in enumerate(header) if c.startswith("FILE"))
    parameters = header[:file_column]
    by_parameters = {tuple(r[:file_column]): r[file_column] for r in rows}
    failures = []

    browser = Browser(args.chromium)
    try:
        target = browser.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        browser.session = browser.send("Target.attachToTarget",
                                       {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            browser.send(domain + ".enable")
        browser.send("Emulation.setDeviceMetricsOverride",
                     {"width": 900, "height": 700, "deviceScaleFactor": 1, "mobile": False})
        browser.send("Page.navigate", {"url": "file://" + db + "/index.html"})

        def shown(previous=None, what=""):
            """Waits for the image to load; checks it is the file the shown parameters name."""
            deadline = time.time() + 10
            while True:
                state = browser.evaluate("""(() => {
                  const img = document.getElementById('image');
                  const v = window.cinemaViewer;
                  return v && v.current ? {
                    file: img.getAttribute('src'), complete: img.complete,
                    width: img.naturalWidth, height: img.naturalHeight,
                    text: document.getElementById('parameters').textContent,
                    fileText: document.getElementById('file').textContent} : null; })()""")
                if state and state["complete"] and state["width"] > 0:
                    break
                if time.time() > deadline:
                    raise AssertionError("%s: no image shown: %s" % (what, state))
                time.sleep(0.05)
            values = dict(pair.split("=", 1) for pair in state["text"].split())
            key = tuple(values.get(p) for p in parameters)
            expected = by_parameters.get(key)
            if expected is None:
                failures.append("%s: parameters shown %s are no row of data.csv" % (what, values))
            elif state["file"] != expected:
                failures.append("%s: shows %s, data.csv names %s for %s"
                                % (what, state["file"], expected, values))
            elif not state["fileText"].endswith(expected):
                failures.append("%s: the file line says %r" % (what, state["fileText"]))
            else:
                w, h = png_size(os.path.join(db, expected))
                if (state["width"], state["height"]) != (w, h):
                    failures.append("%s: image is %dx%d, the PNG %dx%d"
                                    % (what, state["width"], state["height"], w, h))
            if previous is not None and state["file"] == previous["file"]:
                failures.append("%s: the image did not change (%s)" % (what, state["file"]))
            print("%-24s %s -> %s" % (what, state["text"], state["file"]))
            return state

        state = shown(None, "opened")
        if state["file"] != rows[0][file_column]:
            failures.append("opened on %s, not data.csv's first row %s"
                            % (state["file"], rows[0][file_column]))

        def key(name, code):
            for kind in ("rawKeyDown", "keyUp"):
                browser.send("Input.dispatchKeyEvent",
                             {"type": kind, "key": name, "code": name,
                              "windowsVirtualKeyCode": code, "nativeVirtualKeyCode": code})

        if "phi" in parameters and "theta" in parameters:
            for name, code in (("ArrowRight", 39), ("ArrowDown", 40), ("ArrowLeft", 37),
                               ("ArrowUp", 38)):
                key(name, code)
                state = shown(state, "key " + name)
            # A drag across the image, in small moves as a mouse makes them.
            box = browser.evaluate("""(() => { const r = document.getElementById('image')
                .getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; })()""")
            x, y = box[0] + box[2] / 2, box[1] + box[3] / 2
            browser.send("Input.dispatchMouseEvent",
                         {"type": "mousePressed", "x": x, "y": y, "button": "left",
                          "buttons": 1, "clickCount": 1})
            for k in range(1, 21):
                browser.send("Input.dispatchMouseEvent",
                             {"type": "mouseMoved", "x": x + 5 * k, "y": y + 8 * k,
                              "button": "left", "buttons": 1})
            browser.send("Input.dispatchMouseEvent",
                         {"type": "mouseReleased", "x": x + 100, "y": y + 160, "button": "left",
                          "buttons": 0, "clickCount": 1})
            state = shown(state, "drag")

        if args.expect_time:
            if "time" not in parameters:
                failures.append("data.csv has no time column")
            else:
                times = sorted({r[parameters.index("time")] for r in rows}, key=float)
                browser.evaluate("document.getElementById('slider-time').focus()")
                for step in range(1, len(times)):
                    key("ArrowRight", 39)
                    state = shown(state, "time slider")
                    values = dict(pair.split("=", 1) for pair in state["text"].split())
                    if values.get("time") != times[step]:
                        failures.append("time slider step %d shows time %s, not %s"
                                        % (step, values.get("time"), times[step]))

        if args.screenshot:
            shot = browser.send("Page.captureScreenshot", {"format": "png"})["data"]
            import base64
            with open(args.screenshot, "wb") as f:
                f.write(base64.b64decode(shot))
        browser.pump(0.2)
        failures += ["browser: " + p for p in browser.problems()]
    finally:
        browser.close()

    for f in failures:
        print("FAIL " + f)
    if failures:
        sys.exit(1)
    print("viewer of %s: every image shown is the one its parameters name" % db)


if __name__ == "__main__":
    main()
