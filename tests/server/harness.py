"""Starts a real pbgid on 127.0.0.1 (a free port, a temporary data folder) and talks to it with
curl, the way users do. Standard library only."""
import hashlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time


CLIENT = ""  # path of the pbgi client, set by main()


class TestFailure(AssertionError):
    pass


class Skip(Exception):
    """The test cannot run here (not root, no tool); main() exits 77, CTest's SKIP_RETURN_CODE."""


# Lines a sanitizer prints when it finds something; any of them in a daemon's log fails the test.
SANITIZER_REPORTS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "WARNING: ThreadSanitizer",
                     "runtime error:", "ERROR: UndefinedBehaviorSanitizer")


# PBGI_TEST_TIME_SCALE multiplies the suite's own waits (for a job, a phase, a daemon's start and
# stop, a curl, a drain) on a slow build: tests/server/CMakeLists.txt sets it, and CTest's
# TIMEOUT, under ThreadSanitizer (PBGI_TEST_TIME_SCALE, 8 there). It never stretches a limit the
# daemon enforces and a test checks (--head-timeout's 408, a job's --max-job-seconds).
TIME_SCALE = float(os.environ.get("PBGI_TEST_TIME_SCALE") or 1)


def scaled(seconds):
    """`seconds` of waiting for the daemon, times PBGI_TEST_TIME_SCALE."""
    return seconds * TIME_SCALE


def check(cond, what):
    if not cond:
        raise TestFailure(what)


def log(*args):
    print(*args, flush=True)


class Response:
    def __init__(self, status, headers, body):
        self.status = status
        self.headers = headers  # lowercased names
        self.body = body

    def json(self):
        return json.loads(self.body.decode())

    def header(self, name, default=None):
        return self.headers.get(name.lower(), default)

    def __repr__(self):
        return "<%d %s>" % (self.status, self.body[:300])


def sha256(data):
    return hashlib.sha256(data).hexdigest()


class Daemon:
    """One pbgid process and its data folder, which outlives restarts."""

    def __init__(self, exe, workdir, args=(), name="pbgid"):
        self.exe = exe
        self.dir = os.path.join(workdir, name)
        self.data = os.path.join(self.dir, "data")
        os.makedirs(self.dir, exist_ok=True)
        self.args = list(args)
        self.proc = None
        self.port = None
        self.starts = 0
        self.log_path = ""  # set by start()

    def start(self, extra=()):
        port_file = os.path.join(self.dir, "port")
        if os.path.exists(port_file):
            os.remove(port_file)
        self.starts += 1
        self.log_path = os.path.join(self.dir, "log.%d" % self.starts)
        args = self.args + list(extra)
        # PBGI_TEST_THREADS: core's render threads (1 by default; the TSan run in .ci/run uses 2
        # so core's parallel_for runs beside the HTTP and worker threads).
        threads = [] if "--threads" in args else ["--threads",
                                                  os.environ.get("PBGI_TEST_THREADS", "1")]
        cmd = [self.exe, "--listen", "127.0.0.1:0", "--port-file", port_file, "--data-dir",
               self.data, "--log-level", "debug"] + threads + args
        self.logf = open(self.log_path, "w")
        self.proc = subprocess.Popen(cmd, stdout=self.logf, stderr=subprocess.STDOUT)
        deadline = time.time() + scaled(20)
        while time.time() < deadline:
            if self.proc.poll() is not None:
                raise TestFailure("pbgid exited with %d:\n%s" % (self.proc.returncode, self.log()))
            if os.path.exists(port_file):
                with open(port_file) as f:
                    text = f.read().strip()
                if text:
                    self.port = int(text)
                    if self.get("/livez").status == 200:
                        return self
            time.sleep(0.05)
        raise TestFailure("pbgid did not start:\n" + self.log())

    def log(self):
        try:
            with open(self.log_path) as f:
                return f.read()[-6000:]
        except OSError:
            return ""

    def sanitizer_reports(self):
        """Sanitizer report lines from every log this daemon wrote (all its starts)."""
        found = []
        for i in range(1, self.starts + 1):
            try:
                with open(os.path.join(self.dir, "log.%d" % i), errors="replace") as f:
                    for line in f:
                        if any(r in line for r in SANITIZER_REPORTS):
                            found.append("log.%d: %s" % (i, line.strip()))
            except OSError:
                pass
        return found

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(scaled(20))
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc = None

    def kill9(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait()
        self.proc = None

    def url(self, path):
        return "http://127.0.0.1:%d%s" % (self.port, path)

    # curl wrappers -------------------------------------------------------------------------
    def curl(self, path, method=None, data=None, content_type=None, headers=(), timeout=60,
             extra=()):
        tmp = tempfile.mkdtemp(prefix="pbgid-curl-")
        try:
            hdr, out = os.path.join(tmp, "h"), os.path.join(tmp, "b")
            timeout = scaled(timeout)
            cmd = ["curl", "-sS", "-g", "--max-time", str(timeout), "-D", hdr, "-o", out,
                   "-w", "%{http_code}", "-H", "Expect:"]
            if method:
                cmd += ["-X", method]
            if method == "HEAD":
                cmd = [c for c in cmd if c not in ("-X", "HEAD")] + ["-I"]
            if data is not None:
                body = os.path.join(tmp, "in")
                with open(body, "wb") as f:
                    f.write(data if isinstance(data, bytes) else data.encode())
                cmd += ["--data-binary", "@" + body]
            if content_type:
                cmd += ["-H", "Content-Type: " + content_type]
            for h in headers:
                cmd += ["-H", h]
            cmd += list(extra) + [self.url(path)]
            r = subprocess.run(cmd, capture_output=True, timeout=timeout + 10)
            status = int(r.stdout.decode() or 0)
            headers_out = {}
            if os.path.exists(hdr):
                with open(hdr, "rb") as f:
                    blocks = f.read().decode("latin-1").split("\r\n\r\n")
                blocks = [b for b in blocks if b.strip()]
                if blocks:
                    for line in blocks[-1].split("\r\n")[1:]:
                        if ":" in line:
                            k, v = line.split(":", 1)
                            headers_out[k.strip().lower()] = v.strip()
            body_out = b""
            if os.path.exists(out) and method != "HEAD":  # curl -I writes headers to -o
                with open(out, "rb") as f:
                    body_out = f.read()
            return Response(status, headers_out, body_out)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def get(self, path, **kw):
        return self.curl(path, **kw)

    def post_json(self, path, obj, headers=()):
        return self.curl(path, method="POST", data=json.dumps(obj), content_type="application/json",
                         headers=headers)

    def upload(self, scene, content_type="model/gltf-binary"):
        return self.curl("/v1/scenes", method="POST", data=scene, content_type=content_type)

    def submit(self, scene_id, expect=202, **fields):
        body = {"scene": scene_id}
        body.update(fields)
        r = self.post_json("/v1/jobs", body)
        check(r.status == expect, "submit: expected %d, got %r" % (expect, r))
        return r.json()

    def job(self, job_id):
        r = self.get("/v1/jobs/" + job_id)
        check(r.status == 200, "GET job: %r" % r)
        return r.json()

    def wait_job(self, job_id, states=("completed", "failed", "canceled"), timeout=90):
        timeout = scaled(timeout)
        deadline = time.time() + timeout
        while time.time() < deadline:
            j = self.job(job_id)
            if j["state"] in states:
                return j
            time.sleep(0.05)
        raise TestFailure("job %s not %s after %ds: %s" % (job_id, states, timeout, j))

    def wait_phase(self, job_id, phase, timeout=60):
        deadline = time.time() + scaled(timeout)
        while time.time() < deadline:
            j = self.job(job_id)
            if j["state"] == "running" and j["phase"] == phase:
                return j
            check(j["state"] in ("queued", "running"), "job ended early: %s" % j)
            time.sleep(0.02)
        raise TestFailure("job %s never reached phase %s" % (job_id, phase))


def mount_tmpfs_data(d, size, mode):
    """Mounts a tmpfs of `size` (e.g. "8m") with `mode` as daemon d's data folder, for the full-disk
    tests (root only; Skip otherwise). Unmount with umount_data(d)."""
    if os.geteuid() != 0:
        raise Skip("needs root to mount a tmpfs as the data folder")
    os.makedirs(d.data)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=%s,mode=%s" % (size, mode), "tmpfs",
                        d.data], capture_output=True, text=True)
    if r.returncode != 0:
        raise Skip("cannot mount a tmpfs (%s)" % r.stderr.strip())


def umount_data(d):
    subprocess.run(["umount", "-l", d.data], capture_output=True)


def raw_request(port, data, timeout=5.0, read_all=True):
    """Sends raw bytes and returns what came back (for the framing tests curl cannot do)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    s.sendall(data)
    return raw_request_on(s, timeout, read_all)


def raw_request_on(s, timeout=5.0, read_all=False):
    """Reads one response (read_all=False) or everything until close from a socket; closes it."""
    try:
        chunks = []
        deadline = time.time() + timeout
        while time.time() < deadline:
            try:
                c = s.recv(65536)
            except socket.timeout:
                break
            if not c:
                break
            chunks.append(c)
            whole = b"".join(chunks)
            if not read_all and b"\r\n\r\n" in whole:
                head, _, body = whole.partition(b"\r\n\r\n")
                length = 0
                for line in head.split(b"\r\n"):
                    if line.lower().startswith(b"content-length:"):
                        length = int(line.split(b":")[1])
                if len(body) >= length:
                    break
        return b"".join(chunks)
    finally:
        s.close()


def parse_raw(resp):
    head, _, body = resp.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    status = int(lines[0].split()[1]) if lines and len(lines[0].split()) > 1 else 0
    headers = {}
    for line in lines[1:]:
        if ":" in line:
            k, v = line.split(":", 1)
            headers[k.strip().lower()] = v.strip()
    return Response(status, headers, body)


def main(tests):
    """Runs the tests named on the command line: test_pbgid.py --pbgid EXE --source DIR NAME..."""
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbgid", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--client", default="", help="the pbgi client, for the submit/jobs/cancel test")
    ap.add_argument("names", nargs="*")
    a = ap.parse_args()
    # PBGI_TEST_PBGID / PBGI_TEST_CLIENT run the suite against other binaries (a sanitizer build).
    a.pbgid = os.environ.get("PBGI_TEST_PBGID") or a.pbgid
    a.client = os.environ.get("PBGI_TEST_CLIENT") or a.client
    global CLIENT
    CLIENT = a.client
    names = a.names or sorted(tests)
    failed = skipped = 0
    for name in names:
        work = tempfile.mkdtemp(prefix="pbgid-test-%s-" % name)
        daemons = []

        def make(args=(), dname="pbgid"):
            d = Daemon(a.pbgid, work, args, dname)
            daemons.append(d)
            return d

        t0 = time.time()
        try:
            tests[name](make, a.source)
            for d in daemons:
                d.stop()  # a clean exit, so LeakSanitizer reports at exit land in the log
            reports = [r for d in daemons for r in d.sanitizer_reports()]
            check(not reports, "sanitizer reports:\n  " + "\n  ".join(reports[:20]))
            log("PASS %s (%.1f s)" % (name, time.time() - t0))
            shutil.rmtree(work, ignore_errors=True)
        except Skip as e:
            skipped += 1
            log("SKIP %s: %s" % (name, e))
            shutil.rmtree(work, ignore_errors=True)
        except Exception as e:  # noqa: BLE001 - report every failure with the daemon's log
            failed += 1
            log("FAIL %s: %s" % (name, e))
            for d in daemons:
                log("---- %s log ----\n%s" % (d.dir, d.log()))
                for r in d.sanitizer_reports()[:20]:
                    log("sanitizer: " + r)
            log("(work folder kept: %s)" % work)
        finally:
            for d in daemons:
                d.kill9() if d.proc else None
    sys.exit(1 if failed else 77 if skipped and skipped == len(names) else 0)
